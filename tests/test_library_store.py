"""The library file: round trip, version check, atomic writes and concurrent writers."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_library import synthetic_demo

from learning.library import Library, LibraryConfig
from learning.library_store import (
    VERSION,
    LibraryFormatError,
    from_json,
    load,
    locked_update,
    save,
    to_json,
)

ROOT = Path(__file__).resolve().parents[1]


def learned() -> Library:
    lib = Library()
    for i in range(3):
        lib.learn(synthetic_demo(f"d{i}", "reach", ["arc", "zigzag"], seed=i))
    return lib


def test_round_trip_keeps_primitives_values_and_log(tmp_path: Path) -> None:
    lib = learned()
    path = tmp_path / "lib.json"
    save(lib, path)
    back = load(path)
    assert back.summary() == lib.summary()
    assert back.log == lib.log and back.next_id == lib.next_id and back.config == lib.config
    for pid, p in lib.primitives.items():
        for a, b in zip(p.instances, back.primitives[pid].instances, strict=True):
            np.testing.assert_array_equal(a.pos, b.pos)
            np.testing.assert_array_equal(a.force, b.force)
    # learning goes on identically after a reload
    d = synthetic_demo("d3", "reach", ["arc", "helix"], seed=3)
    assert lib.learn(d) == back.learn(d)
    assert [p.name for p in tmp_path.iterdir()] == ["lib.json"]  # no temporary file left


def test_newer_version_and_foreign_files_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "lib.json"
    obj = to_json(learned())
    obj["version"] = VERSION + 1
    path.write_text(json.dumps(obj))
    with pytest.raises(LibraryFormatError, match=f"version {VERSION + 1} is newer"):
        load(path)
    path.write_text(json.dumps({"format": "something else"}))
    with pytest.raises(LibraryFormatError, match="not a primitive library"):
        load(path)
    path.write_text("{trunc")
    with pytest.raises(LibraryFormatError, match="not JSON"):
        load(path)


WRITER = """
import sys
sys.path[:0] = [{root!r}, {tests!r}]
from test_library import synthetic_demo
from learning.library_store import locked_update
for i in range(4):
    name = f"{{sys.argv[1]}}{{i}}"
    locked_update(sys.argv[2], lambda lib: lib.learn(synthetic_demo(name, "reach", ["arc"], i)))
"""


def test_two_processes_writing_at_once_lose_nothing(tmp_path: Path) -> None:
    path = tmp_path / "lib.json"
    code = WRITER.format(root=str(ROOT), tests=str(ROOT / "tests"))
    procs = [
        subprocess.Popen([sys.executable, "-c", code, tag, str(path)], stderr=subprocess.PIPE)
        for tag in ("a", "b")
    ]
    for p in procs:
        _, err = p.communicate(timeout=60)
        assert p.returncode == 0, err.decode()
    lib = load(path)
    assert sorted(lib.demos) == sorted(f"{t}{i}" for t in "ab" for i in range(4))
    # one arc primitive with all 8 arcs, one hold primitive with the 2 dwells of each demo
    assert sorted(len(p.instances) for p in lib.primitives.values()) == [8, 16]
    assert locked_update(path, lambda lib: len(lib.demos)) == 8


def test_version_1_library_loads_as_free_frame_without_holds(tmp_path: Path) -> None:
    lib = Library(config=LibraryConfig(vertical=False, holds=False))
    lib.learn(synthetic_demo("d0", "reach", ["arc", "zigzag"], 0, any_rotation=True))
    obj = to_json(lib)
    obj["version"] = 1
    for key in ("vertical", "holds"):
        del obj["config"][key]
    for p in obj["primitives"]:
        for inst in p["instances"]:
            del inst["vertical"], inst["still"]
    old = from_json(obj)
    assert (old.config.vertical, old.config.holds) == (False, False)
    # it keeps learning in its own frames: the same shapes turned any way are instances
    changes = old.learn(synthetic_demo("d1", "reach", ["arc", "zigzag"], 1, any_rotation=True))
    assert [c.kind for c in changes] == ["instance", "instance"]
