"""The hierarchical model on the sample recordings: incremental updates, recognition of what
it learned, the streaming forward recursion against hmmlearn, labels never read, and the
model file round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from learning.hmm import store
from learning.hmm.features import arm_observations
from learning.hmm.model import HierarchicalModel
from learning.hmm.recognize import recognize
from learning.hmm.streaming import ArmSample, StreamingRecognizer
from learning.library import (
    ArmTrack,
    Demonstration,
    Library,
    closed_jaws,
    hold_state,
    piece_cuts,
)
from ui.learn_command import demonstration
from workcell.recording import ARMS, load_recording

SAMPLES = Path(__file__).resolve().parents[1] / "recordings" / "samples"
ORDER = ("handover_seed0001", "knot1_seed0012", "handover_back_seed0001", "handover_seed0000")


@pytest.fixture(scope="module")
def learned() -> tuple[Library, HierarchicalModel, dict[str, list]]:
    lib, model = Library(), HierarchicalModel()
    changes = {}
    for name in ORDER:
        changes[name] = model.learn(demonstration(SAMPLES / f"{name}.mcap"), lib)
    return lib, model, changes


def test_each_demonstration_updates_every_level(learned):
    lib, model, changes = learned
    kinds = {
        name: [c.kind for c in ch if c.subject in model.skills] for name, ch in changes.items()
    }
    assert kinds["handover_seed0001"] == ["new_skill"]
    assert kinds["knot1_seed0012"] == ["new_skill"]
    assert kinds["handover_back_seed0001"] == ["new_skill"]
    assert kinds["handover_seed0000"][0] in ("new_entry", "known")
    assert model.skills == ["handover", "handover_back", "knot1"]
    assert sum(c for *_, c in model.dictionary.entries()) == len(ORDER)
    # every primitive of the library with an instance from these demos has its character
    assert {f"p{pid}" for pid in lib.primitives} == set(model.characters)
    # characters whose instances did not change were not refitted by the last demonstration
    refit = {c.subject for c in changes["handover_seed0000"] if c.kind in ("fit", "refit")}
    assert refit and len(refit) < len(model.characters)


def test_learned_demonstrations_are_recognized_as_their_skill(learned):
    _, model, _ = learned
    for name in ORDER:
        r = recognize(model, demonstration(SAMPLES / f"{name}.mcap"))
        assert r.skills[0][0] == name.rsplit("_seed", 1)[0], (name, r.skills)
        assert r.skills[0][1] > 0.9
        assert abs(sum(q for _, q in r.skills) - 1.0) < 1e-9
        assert abs(sum(q for _, q in r.word_skills) - 1.0) < 1e-9
        assert set(r.word_log_scores) == set(model.skills)
        assert all(np.isfinite(v) for v in r.word_log_scores.values())
        starts = [p.start_s for p in r.primitives]
        assert starts == sorted(starts) and all(p.end_s > p.start_s for p in r.primitives)


def test_decoded_holds_are_the_library_holds_of_their_gripper_states(learned):
    lib, model, _ = learned
    holds = {
        f"p{p.id}": (*p.instances[0].grip, p.instances[0].loaded)
        for p in lib.primitives.values()
        if p.instances[0].still
    }
    assert model.holds == holds and len(set(holds.values())) >= 2
    assert any(loaded for *_, loaded in holds.values())  # the samples hold still under load
    demo = demonstration(SAMPLES / "handover_back_seed0001.mcap")
    spans = recognize(model, demo).primitives
    t = np.asarray(demo.t)
    cut_s = piece_cuts(demo)
    cuts = np.searchsorted(t, cut_s)
    still_pieces = 0
    for arm in demo.arms:
        mine = [s for s in spans if s.arm == arm]
        assert all(a.end_s <= b.start_s + 1e-9 for a, b in zip(mine, mine[1:]))  # no overlap
        closed = closed_jaws(t, demo.arms[arm].grip)
        for s in mine:  # a span named a hold is still, with the hold's gripper states
            i0, i1 = np.searchsorted(t, s.start_s), min(np.searchsorted(t, s.end_s), len(t) - 1)
            if s.name in holds:
                assert hold_state(t, demo.arms[arm], closed, int(i0), int(i1)) == holds[s.name]
        last = max(x.end_s for x in mine)  # the observations may stop before the samples
        moving = []  # (t0, t1) s of the pieces that are not holds
        for k, (i0, i1) in enumerate(zip(cuts[:-1], cuts[1:])):
            t0, t1 = cut_s[k], min(cut_s[k + 1], last)
            state = hold_state(t, demo.arms[arm], closed, int(i0), int(min(i1, len(t) - 1)))
            if state is None or state not in holds.values():
                moving.append((t0, t1))
                continue
            still_pieces += 1  # every still piece is decoded whole as its hold
            inside = [s for s in mine if s.end_s > t0 + 1e-9 and s.start_s < t1 - 1e-9]
            assert len(inside) == 1, (arm, t0, [(s.name, s.start_s, s.end_s) for s in inside])
            s = inside[0]
            assert holds.get(s.name) == state, (arm, t0, s)
            assert s.start_s <= t0 + 1e-9 and s.end_s >= t1 - 1e-9, (arm, t0, t1, s)
        for s in mine:  # and a hold is decoded in no moving piece
            if s.name in holds:
                assert not any(s.end_s > a + 1e-9 and s.start_s < b - 1e-9 for a, b in moving), s
    assert still_pieces >= 10


def test_streaming_forward_equals_hmmlearn_on_the_same_prefix(learned):
    _, model, _ = learned
    demo = demonstration(SAMPLES / "knot1_seed0012.mcap")
    rec = StreamingRecognizer(model)
    n = 600  # samples: 60 observations
    for i in range(n):
        rec.push(
            {
                a: ArmSample(tr.pos[i], tr.quat[i], tr.force[i], float(tr.grip[i]))
                for a, tr in demo.arms.items()
            }
        )
    assert rec.t_obs == n // 10
    assert any(f._dense.size for f in rec.filters.values())  # the dense exit block is used
    for (skill, arm), f in rec.filters.items():
        tr = demo.arms[arm]
        o = arm_observations(demo.t[:n], tr.pos[:n], tr.quat[:n], tr.force[:n], tr.grip[:n])
        ref = model.composite(skill, arm).to_hmmlearn(model.table).score(o.x)
        assert abs(f.log_likelihood() - ref) <= 1e-9 * abs(ref), (skill, arm)
    post = rec.skill_posterior()
    assert abs(sum(post.values()) - 1.0) < 1e-12
    assert abs(sum(rec.primitive_posterior("left").values()) - 1.0) < 1e-9


def _with_labels(path: Path) -> Demonstration:
    """The demonstration built from the recording as stored, scripted labels included."""
    rec = load_recording(path)
    assert rec.metadata.labels["phases"]  # the labels are there to be ignored
    s = rec.samples
    assert s is not None
    arms = {
        a: ArmTrack(
            *(np.asarray(s.field(f"{a}/{f}")) for f in ("tip_pos", "tip_quat", "force", "grip"))
        )
        for a in ARMS
    }
    return Demonstration(path.name, rec.metadata.task, np.asarray(s.t), arms)


def test_recognition_does_not_depend_on_the_labels(learned):
    _, model, _ = learned
    path = SAMPLES / "knot2_seed0001.mcap"
    stripped = recognize(model, demonstration(path)).to_json()
    labelled = recognize(model, _with_labels(path)).to_json()
    assert stripped == labelled


def test_model_file_round_trip_loses_nothing(learned, tmp_path):
    lib, model, _ = learned
    path = store.model_path(tmp_path / "lib.json")
    assert path.name == "lib.hmm.npz"
    store.save(model, path)
    back = store.load(path)
    assert list(back.demos) == list(model.demos)
    assert back.sequences == model.sequences and back.fitted_on == model.fitted_on
    assert back.log == model.log
    assert back.dictionary.entries() == model.dictionary.entries()
    for name, c in model.characters.items():
        b = back.characters[name]
        assert b.log_length == c.log_length and b.exit_prob == c.exit_prob
        for k in ("startprob", "transmat", "means", "variances"):
            np.testing.assert_array_equal(getattr(b, k), getattr(c, k))
    demo = demonstration(SAMPLES / "handover_seed0001.mcap")
    assert recognize(back, demo).to_json() == recognize(model, demo).to_json()
    # a newer version is refused with a message naming it
    import json

    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    meta["version"] = store.VERSION + 1
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "newer.npz", **arrays)
    with pytest.raises(store.ModelFormatError, match="newer"):
        store.load(tmp_path / "newer.npz")
    # a model fitted on other observation features (an older file names none) is refused
    meta["version"] = store.VERSION
    del meta["features"]
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "older.npz", **arrays)
    with pytest.raises(store.ModelFormatError, match="fitted on 10 observation features"):
        store.load(tmp_path / "older.npz")


def test_a_run_the_library_joined_is_one_character_in_the_word_sequence() -> None:
    """The library joins the two pieces of a stopped arc into one instance of the arc
    primitive; the model must label that whole span with the arc's symbol (it looked the
    pieces up by their own spans, found no primitive and called the motion rest)."""
    from test_library import motions, stopped_arc_demo, synthetic_demo

    from learning.hmm.model import symbol

    lib, model = Library(), HierarchicalModel()
    for i in range(3):
        model.learn(synthetic_demo(f"d{i}", "reach", ["arc"], seed=i), lib)
    demo = stopped_arc_demo()
    model.learn(demo, lib)
    (arc,) = motions(lib)
    runs = model.sequences[demo.name]["left"]
    obs_t = model.demos[demo.name].obs["left"].t
    arc_s = sum(obs_t[r.end - 1] - obs_t[r.start] for r in runs if r.symbol == symbol(arc.id))
    assert arc_s > 1.0  # the whole move, stop included (about 1.3 s), not rest
