"""The library on disk: one versioned JSON file, written atomically under an exclusive lock.

Format (`FORMAT`, `VERSION`; docs/learning-library.md): {"format", "version", "next_id",
"config", "demos", "log", "primitives": [{"id", "value", "updates", "instances": [{"pos",
"ori", "force" (M x 3 lists), "duration_s", "grip", "source", "vertical", "still", "loaded",
"skill"}], "legendre", "ranges"}]}.
"legendre" and "ranges" are derived, written for readers of the file and ignored when loading.

Writes go to a temporary file in the same directory, are flushed to disk and renamed over the
library (`os.replace` is atomic on POSIX), so a reader sees the old or the new file, never half
of one. `locked_update` holds an exclusive `fcntl.flock` on `LIB.lock` around read, modify and
write, so two processes learning into the same library serialize instead of losing an update.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from learning.exceptions import LearningError
from learning.library import Change, Library, LibraryConfig
from learning.primitives import Primitive, Segment

FORMAT = "skill-workcell-primitive-library"
VERSION = 3  # 2: segments carry "vertical" and "still"; config "vertical" and "holds";
# 3: segments carry "loaded" (older files: every hold slack)

T = TypeVar("T")


class LibraryFormatError(LearningError):
    """A library file is not one, is damaged, or has a version this code cannot read."""


def _segment_json(s: Segment, skill: str) -> dict[str, Any]:
    return {
        "pos": s.pos.tolist(),
        "ori": s.ori.tolist(),
        "force": s.force.tolist(),
        "duration_s": s.duration_s,
        "grip": list(s.grip),
        "source": list(s.source),
        "vertical": s.vertical,
        "still": s.still,
        "loaded": s.loaded,
        "skill": skill,
    }


def to_json(lib: Library) -> dict[str, Any]:
    """The library as the documented JSON object."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "next_id": lib.next_id,
        "config": dataclasses.asdict(lib.config),
        "demos": list(lib.demos),
        "log": [dataclasses.asdict(c) for c in lib.log],
        "primitives": [
            {
                "id": p.id,
                "value": p.value,
                "updates": p.updates,
                "instances": [
                    _segment_json(s, k) for s, k in zip(p.instances, p.instance_skills, strict=True)
                ],
                "legendre": {k: v.tolist() for k, v in p.legendre().items()},
                "ranges": {k: list(v) for k, v in p.ranges().items()},
            }
            for p in lib.primitives.values()
        ],
    }


def from_json(obj: Any, origin: str = "library") -> Library:
    """Rebuild a library from `to_json`'s object.

    Raises:
        LibraryFormatError: not a library, a newer version, or missing fields.
    """
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        raise LibraryFormatError(f"{origin}: not a primitive library (format {FORMAT!r} expected)")
    version = obj.get("version")
    if not isinstance(version, int) or version > VERSION:
        raise LibraryFormatError(
            f"{origin}: library version {version!r} is newer than this code reads ({VERSION}); "
            "upgrade skill-workcell"
        )
    try:
        prims = {}
        for p in obj["primitives"]:
            inst = [
                Segment(
                    np.asarray(s["pos"], dtype=np.float64).reshape(-1, 3),
                    np.asarray(s["ori"], dtype=np.float64).reshape(-1, 3),
                    np.asarray(s["force"], dtype=np.float64).reshape(-1, 3),
                    float(s["duration_s"]),
                    (bool(s["grip"][0]), bool(s["grip"][1])),
                    (
                        str(s["source"][0]),
                        str(s["source"][1]),
                        float(s["source"][2]),
                        float(s["source"][3]),
                    ),
                    vertical=bool(s.get("vertical", False)),
                    still=bool(s.get("still", False)),
                    loaded=bool(s.get("loaded", False)),
                )
                for s in p["instances"]
            ]
            skills = [str(s["skill"]) for s in p["instances"]]
            prims[int(p["id"])] = Primitive(
                int(p["id"]), inst, skills, float(p["value"]), int(p["updates"])
            )
        log = [
            Change(c["kind"], tuple(c["primitives"]), c["reason"], c["demo"], c["numbers"])
            for c in obj["log"]
        ]
        # version 1 libraries were learned in free frames and without holds
        config = {"vertical": False, "holds": False} if version < 2 else {}
        config.update(obj["config"])
        return Library(prims, list(obj["demos"]), log, int(obj["next_id"]), LibraryConfig(**config))
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise LibraryFormatError(f"{origin}: damaged library ({exc!r})") from exc


def load(path: str | os.PathLike[str]) -> Library:
    """Read a library; a missing file is an empty library."""
    p = Path(path)
    if not p.exists():
        return Library()
    try:
        obj = json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LibraryFormatError(f"{p}: not JSON ({exc})") from exc
    return from_json(obj, str(p))


def save(lib: Library, path: str | os.PathLike[str]) -> None:
    """Write atomically: temporary file in the same directory, fsync, rename."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent or ".")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp's 0600 would make the library private
        with os.fdopen(fd, "w") as f:
            json.dump(to_json(lib), f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def locked(path: str | os.PathLike[str]) -> Iterator[None]:
    """Hold the exclusive lock of library `path` (on `path`.lock, created if needed)."""
    lock = Path(f"{os.fspath(path)}.lock")
    with open(lock, "a") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def locked_update(path: str | os.PathLike[str], update: Callable[[Library], T]) -> T:
    """Load, `update` in place and save the library under its lock; returns `update`'s result."""
    with locked(path):
        lib = load(path)
        out = update(lib)
        save(lib, path)
        return out
