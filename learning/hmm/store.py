"""The hierarchical model on disk, next to the library: `LIB.hmm.npz`, versioned and atomic.

One numpy `.npz` archive: the array "meta" holds a JSON object {"format", "version", "demos":
[{"name", "skill", "arms", "segments"}], "characters": [{"name", "exit_prob", "bic", "n_obs",
"fitted_on"}], "rest": {...} or null, "sequences": {demo: {arm: [[symbol, start, end]]}},
"log": [{"kind", "subject", "demo", "reason"}], "holds": {symbol: [closed_start, closed_end,
loaded]} (absent in older files: no hold rule; without "loaded": slack), "features": the
observation features' names (`learning.hmm.features.FEATURE_NAMES`; absent in older files:
the first `LEGACY_FEATURES`); a file fitted on other features is refused}; the arrays are the
observations of every
demonstration ("obs{i}_{arm}_t", "obs{i}_{arm}_x") and the parameters of every character
("char{j}_startprob", "_transmat", "_means", "_variances"; "rest_*" for the rest model). Word
models and the dictionary are recounted from "sequences" on loading, so nothing is lost and
nothing is stored twice. Writes go to a temporary file in the same directory, fsynced and
renamed over the old one; take `learning.library_store.locked(LIB)` around read-modify-write.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from learning.hmm.character import CharacterHMM
from learning.hmm.exceptions import ModelFormatError
from learning.hmm.features import FEATURE_NAMES, Observations
from learning.hmm.model import DemoRecord, HierarchicalModel, ModelChange
from learning.hmm.words import Run

FORMAT = "skill-workcell-hierarchical-hmm"
VERSION = 1
PARAMS = ("startprob", "transmat", "means", "variances")
LEGACY_FEATURES = 10  # files without "features" were fitted on the first 10 of FEATURE_NAMES


def model_path(library: str | os.PathLike[str]) -> Path:
    """The model file beside library file `library` (`lib.json` -> `lib.hmm.npz`)."""
    p = Path(library)
    return p.with_name(f"{p.stem}.hmm.npz")


def _char_meta(c: CharacterHMM) -> dict[str, Any]:
    return {
        "name": c.name,
        "exit_prob": c.exit_prob,
        "bic": c.bic,
        "n_obs": c.n_obs,
        "log_length": list(c.log_length),
    }


def _char(meta: dict[str, Any], arrays: Any, prefix: str) -> CharacterHMM:
    return CharacterHMM(
        name=str(meta["name"]),
        **{k: np.asarray(arrays[f"{prefix}_{k}"], dtype=np.float64) for k in PARAMS},
        exit_prob=float(meta["exit_prob"]),
        bic=float(meta["bic"]),
        n_obs=int(meta["n_obs"]),
        log_length=(float(meta["log_length"][0]), float(meta["log_length"][1])),
    )


def save(model: HierarchicalModel, path: str | os.PathLike[str]) -> None:
    """Write the model atomically (module docstring)."""
    arrays: dict[str, np.ndarray] = {}
    demos = []
    for i, rec in enumerate(model.demos.values()):
        for arm, o in rec.obs.items():
            arrays[f"obs{i}_{arm}_t"], arrays[f"obs{i}_{arm}_x"] = o.t, o.x
        demos.append(
            {
                "name": rec.name,
                "skill": rec.skill,
                "arms": list(rec.obs),
                "segments": [list(s) for s in rec.segments],
            }
        )
    chars = []
    for j, c in enumerate(model.characters.values()):
        for k in PARAMS:
            arrays[f"char{j}_{k}"] = getattr(c, k)
        chars.append({**_char_meta(c), "fitted_on": [list(s) for s in model.fitted_on[c.name]]})
    if model.rest is not None:
        for k in PARAMS:
            arrays[f"rest_{k}"] = getattr(model.rest, k)
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "demos": demos,
        "characters": chars,
        "rest": None if model.rest is None else _char_meta(model.rest),
        "sequences": {
            d: {a: [[r.symbol, r.start, r.end] for r in rs] for a, rs in runs.items()}
            for d, runs in model.sequences.items()
        },
        "log": [vars(c) for c in model.log],
        "holds": {s: list(g) for s, g in model.holds.items()},
        "features": list(FEATURE_NAMES),
    }
    arrays["meta"] = np.array(json.dumps(meta))
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)  # type: ignore[arg-type]
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def load(path: str | os.PathLike[str]) -> HierarchicalModel:
    """Read a model; a missing file is an empty model.

    Raises:
        ModelFormatError: not a model file, a newer version, or damaged.
    """
    p = Path(path)
    if not p.exists():
        return HierarchicalModel()
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(str(arrays["meta"]))
    except (OSError, ValueError, KeyError) as exc:
        raise ModelFormatError(f"{p}: not a hierarchical model file ({exc})") from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ModelFormatError(f"{p}: not a hierarchical model (format {FORMAT!r} expected)")
    if not isinstance(meta.get("version"), int) or meta["version"] > VERSION:
        raise ModelFormatError(
            f"{p}: model version {meta.get('version')!r} is newer than this code reads "
            f"({VERSION}); upgrade skill-workcell"
        )
    features = meta.get("features", list(FEATURE_NAMES[:LEGACY_FEATURES]))
    if features != list(FEATURE_NAMES):
        raise ModelFormatError(
            f"{p}: the model was fitted on {len(features)} observation features "
            f"({', '.join(map(str, features))}); this code computes {len(FEATURE_NAMES)} "
            f"({', '.join(FEATURE_NAMES)}). Learn the recordings again into a new library"
        )
    try:
        m = HierarchicalModel()
        for i, d in enumerate(meta["demos"]):
            obs = {
                a: Observations(arrays[f"obs{i}_{a}_t"], arrays[f"obs{i}_{a}_x"]) for a in d["arms"]
            }
            segs = tuple((str(a), float(t0), float(t1)) for a, t0, t1 in d["segments"])
            m.demos[d["name"]] = DemoRecord(d["name"], d["skill"], obs, segs)
        for j, c in enumerate(meta["characters"]):
            m.characters[c["name"]] = _char(c, arrays, f"char{j}")
            m.fitted_on[c["name"]] = tuple(
                (str(a), str(b), float(t0), float(t1)) for a, b, t0, t1 in c["fitted_on"]
            )
        if meta["rest"] is not None:
            m.rest = _char(meta["rest"], arrays, "rest")
        m.sequences = {
            d: {a: [Run(str(s), int(b), int(e)) for s, b, e in rs] for a, rs in runs.items()}
            for d, runs in meta["sequences"].items()
        }
        m.log = [ModelChange(**c) for c in meta["log"]]
        m.holds = {  # older files name no load: slack
            str(s): (bool(g[0]), bool(g[1]), bool(g[2]) if len(g) > 2 else False)
            for s, g in meta.get("holds", {}).items()
        }
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFormatError(f"{p}: damaged model ({exc!r})") from exc
    m.rebuild_words()
    return m
