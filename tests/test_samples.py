"""The sample recordings shipped in recordings/samples/: complete, current, small."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from workcell.model import default_scene_path, model_sha256
from workcell.recording import load_recording
from workcell.replay import replay_recording

SAMPLES = Path(__file__).resolve().parent.parent / "recordings" / "samples"
SIZE_LIMIT = 20e6  # bytes, the bar for the whole set
SAMPLE_TASKS = ("handover", "handover_back", "knot1", "knot2")


def _files() -> list[Path]:
    return sorted(SAMPLES.glob("*.mcap"))


def test_samples_are_small() -> None:
    assert sum(p.stat().st_size for p in _files()) < SIZE_LIMIT


@pytest.mark.parametrize("task", SAMPLE_TASKS)
def test_each_task_has_samples(task: str) -> None:
    tasks = [load_recording(p).metadata.task for p in _files()]
    assert tasks.count(task) >= 1, f"regenerate: workcell demo {task} --n 2 --out {SAMPLES}"


def test_samples_match_the_current_model() -> None:
    current = model_sha256(default_scene_path())
    stale = [p.name for p in _files() if load_recording(p).metadata.model_sha256 != current]
    assert not stale, f"the model changed; regenerate {stale} (see recordings/README.md)"


def test_samples_carry_labels_that_stripping_removes() -> None:
    rec = load_recording(_files()[0])
    assert rec.metadata.labels["phases"] and rec.metadata.labels["skill"] == rec.metadata.task
    bare = rec.without_labels()
    assert bare.metadata.labels == {}
    np.testing.assert_array_equal(bare.samples.rows, rec.samples.rows)


def test_a_sample_replays_bit_for_bit() -> None:
    # current with the simulation's code, not only with the model (recordings/README.md)
    report = replay_recording(load_recording(SAMPLES / "handover_seed0001.mcap"))
    assert report.arithmetic_matches and report.engine_matches
    assert report.samples_compared > 3000 and report.identical, report
