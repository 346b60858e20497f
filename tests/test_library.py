"""The incremental library on synthetic demonstrations with planted primitives."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from learning.library import (
    ArmTrack,
    Change,
    Demonstration,
    Library,
    LibraryConfig,
    hold_state,
    is_still,
)
from learning.primitives import (
    THRESHOLD_INIT,
    THRESHOLD_MAX,
    Primitive,
    curve_distance,
    describe_segment,
)

RATE_HZ = 200.0
DWELL_S = 0.3  # s, still between moves: the segmentation's dwell cue separates them


def shape(name: str, u: np.ndarray) -> np.ndarray:
    """(N, 3) path, m, of a planted primitive at path parameter u in [0, 1]."""
    if name == "arc":  # half circle, radius 2 cm, lifting 1 cm
        a = np.pi * u
        return np.column_stack([0.02 * (1 - np.cos(a)), 0.02 * np.sin(a), 0.01 * u])
    if name == "zigzag":  # 4 cm line with a 1.5 cm S across it
        return np.column_stack([0.04 * u, 0.015 * np.sin(2 * np.pi * u), 0.0 * u])
    if name == "helix":  # two turns of radius 1 cm over 3 cm
        a = 4 * np.pi * u
        return np.column_stack([0.01 * np.cos(a) - 0.01, 0.01 * np.sin(a), 0.03 * u])
    raise ValueError(name)


def synthetic_demo(
    name: str,
    skill: str,
    moves: list[str],
    seed: int,
    *,
    duration_s: float = 1.0,
    any_rotation: bool = False,
) -> Demonstration:
    """One arm performing `moves` (smoothstep timing, dwells between), in a random world pose:
    turned about the vertical (the workcell's task frames), or any way with `any_rotation`."""
    rng = np.random.default_rng(seed)
    if any_rotation:
        world = Rotation.random(random_state=seed).as_matrix()
    else:
        world = Rotation.from_euler("z", rng.uniform(-np.pi, np.pi)).as_matrix()
    n_dwell = int(DWELL_S * RATE_HZ)
    parts, quats = [np.zeros((n_dwell, 3))], [np.zeros((n_dwell, 3))]
    for m in moves:
        n = int(duration_s * rng.uniform(0.9, 1.1) * RATE_HZ)
        u = np.linspace(0.0, 1.0, n)
        s = u * u * (3 - 2 * u)
        path = shape(m, s) * rng.uniform(0.95, 1.05) + parts[-1][-1]
        rotvec = quats[-1][-1] + np.outer(s, [0.0, 0.0, 0.5 if m == "arc" else -0.3])
        parts += [path, np.repeat(path[-1:], n_dwell, axis=0)]
        quats += [rotvec, np.repeat(rotvec[-1:], n_dwell, axis=0)]
    pos = np.concatenate(parts) @ world.T + rng.normal(0, 1.0, 3)
    pos += rng.normal(0.0, 5e-5, pos.shape)  # tremor-sized noise, m
    xyzw = Rotation.from_matrix(world) * Rotation.from_rotvec(np.concatenate(quats))
    quat = np.roll(xyzw.as_quat(), 1, axis=1)  # wxyz
    force = rng.normal(0.0, 0.01, pos.shape)
    t = np.arange(len(pos)) / RATE_HZ
    arm = ArmTrack(pos, quat, force, np.ones(len(pos)))
    return Demonstration(name, skill, t, {"left": arm})


def motions(lib: Library) -> list[Primitive]:
    """The library's primitives that are motions (not holds)."""
    return [p for p in lib.primitives.values() if not p.instances[0].still]


def motion_changes(changes: list[Change]) -> list[Change]:
    return [c for c in changes if " hold " not in c.reason]


@pytest.mark.parametrize("any_rotation", [False, True])
def test_planted_segment_becomes_one_primitive_with_all_its_instances(any_rotation: bool) -> None:
    lib = Library(config=LibraryConfig(vertical=not any_rotation))
    for i in range(4):
        lib.learn(
            synthetic_demo(f"d{i}", "reach", ["arc", "zigzag"], seed=i, any_rotation=any_rotation)
        )
    moving = motions(lib)
    assert len(moving) == 2
    assert sorted(len(p.instances) for p in moving) == [4, 4]
    assert all(p.skills == {"reach": 4} for p in moving)
    kinds = [c.kind for c in motion_changes(lib.log)]
    assert kinds.count("create") == 2 and kinds.count("instance") == 6
    # both matched in all three later demos: V = 1 - 0.5 * 0.7^3
    assert all(abs(p.value - (1 - 0.5 * 0.7**3)) < 1e-12 for p in moving)
    # the three dwells of every demo (before, between, after the moves) are one hold primitive
    holds = [p for p in lib.primitives.values() if p.instances[0].still]
    assert [len(p.instances) for p in holds] == [12]


def test_vertical_frame_tells_a_lift_from_a_slide() -> None:
    """A straight 2 cm lift and a straight 2 cm slide along the pad: the same shape for a
    frame free to turn any way, different ones when the vertical is kept."""
    t = np.linspace(0.0, 1.0, 200)
    s = (t * t * (3 - 2 * t))[:, None]
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
    force = np.zeros((t.size, 3))
    lift, slide = s * [0.0, 0.0, 0.02], s * [0.02, 0.0, 0.0]
    free = [describe_segment(t, p, quat, force, (True, True)) for p in (lift, slide)]
    assert curve_distance(*free) < 1e-9
    kept = [describe_segment(t, p, quat, force, (True, True), vertical=True) for p in (lift, slide)]
    assert curve_distance(*kept) > THRESHOLD_INIT  # a one-instance lift does not take the slide


def test_unrelated_segment_becomes_a_new_primitive() -> None:
    lib = Library()
    lib.learn(synthetic_demo("d0", "reach", ["arc", "zigzag"], seed=0))
    changes = motion_changes(lib.learn(synthetic_demo("d1", "reach", ["arc", "helix"], seed=1)))
    assert [c.kind for c in changes] == ["instance", "create"]
    assert changes[1].numbers["nearest"] > THRESHOLD_MAX  # far beyond any threshold
    assert len(motions(lib)) == 3


def test_a_hold_is_never_pruned() -> None:
    """A hold is known by its gripper states and load: a low value does not remove it (a rare
    hold, pruned, would leave the stretches that show it unknown)."""
    lib = Library()
    lib.learn(synthetic_demo("d0", "reach", ["arc", "zigzag"], seed=0))
    holds = [p for p in lib.primitives.values() if p.instances[0].still]
    assert holds
    for p in lib.primitives.values():
        p.value, p.updates = -1.0, 10  # far below the prune level, even after one update
    changes = lib.learn(synthetic_demo("d1", "reach", ["arc"], seed=1))
    pruned = {pid for c in changes if c.kind == "prune" for pid in c.primitives}
    assert pruned and all(p.id in lib.primitives and p.id not in pruned for p in holds)


def test_unused_primitive_is_pruned_by_value() -> None:
    lib = Library()
    lib.learn(synthetic_demo("d0", "reach", ["arc", "zigzag"], seed=0))
    zig = max(lib.primitives)
    for i in range(1, 3):
        lib.learn(synthetic_demo(f"d{i}", "reach", ["arc"], seed=i))
        assert zig in lib.primitives
    changes = lib.learn(synthetic_demo("d3", "reach", ["arc"], seed=3))
    prune = [c for c in changes if c.kind == "prune"]
    assert [c.primitives for c in prune] == [(zig,)]
    assert abs(prune[0].numbers["value"] - 0.5 * 0.7**3) < 1e-12
    # a demonstration of another skill is no evidence against a primitive
    lib2 = Library()
    lib2.learn(synthetic_demo("d0", "reach", ["arc", "zigzag"], seed=0))
    for i in range(1, 5):
        lib2.learn(synthetic_demo(f"d{i}", "other", ["helix"], seed=i))
    assert all(p.updates == 0 for p in lib2.primitives.values() if "reach" in p.skills)


def test_close_primitives_fuse_when_forced() -> None:
    demos = [synthetic_demo(f"d{i}", "reach", ["arc", "zigzag"], seed=i) for i in range(2)]
    apart = Library(config=LibraryConfig(threshold_scale=0.01, fuse_distance=0.0))
    for d in demos:
        apart.learn(d)
    assert len(motions(apart)) == 4
    fused = Library(config=LibraryConfig(threshold_scale=0.01, fuse_distance=0.3))
    for d in demos:
        fused.learn(d)
    assert len(motions(fused)) == 2
    fuses = [c for c in fused.log if c.kind == "fuse"]
    assert len(fuses) == 2 and all(c.numbers["distance"] < 0.3 for c in fuses)
    assert sorted(len(p.instances) for p in motions(fused)) == [2, 2]


def test_primitive_with_two_clusters_splits() -> None:
    lib = Library(config=LibraryConfig(threshold_scale=100.0))  # everything matches
    for i in range(2):
        lib.learn(synthetic_demo(f"d{i}", "reach", ["arc", "zigzag"], seed=i))
    assert len(motions(lib)) == 1
    changes = lib.learn(synthetic_demo("d2", "reach", ["arc", "zigzag"], seed=2))
    splits = [c for c in changes if c.kind == "split"]
    assert len(splits) == 1 and splits[0].numbers["between"] > 3 * splits[0].numbers["within"]
    assert sorted(len(p.instances) for p in motions(lib)) == [3, 3]
    # each side holds one shape: the arc instances are closer to each other than to the zigzags
    ext = [sorted(s.params()["rotation_rad"] for s in p.instances) for p in motions(lib)]
    assert all(np.ptp(e) < 0.2 for e in ext)


def stopped_arc_demo(name: str = "s", seed: int = 7) -> Demonstration:
    """A synthetic arc demo that stops for 0.3 s half-way through its move."""
    stopped = synthetic_demo(name, "reach", ["arc"], seed=seed)
    arm = stopped.arms["left"]
    mid = int((DWELL_S + 0.5) * RATE_HZ)  # the move runs from DWELL_S for about 1 s
    n_stop = int(0.3 * RATE_HZ)

    def stop(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[:mid], np.repeat(x[mid : mid + 1], n_stop, axis=0), x[mid:]])

    track = ArmTrack(stop(arm.pos), stop(arm.quat), stop(arm.force), stop(arm.grip))
    return Demonstration(name, "reach", np.arange(len(track.pos)) / RATE_HZ, {"left": track})


def test_decompose_joins_pieces_that_a_stop_split() -> None:
    """Arcs learned whole; a later arc stops for 0.3 s half-way, so the boundaries cut it in
    two. Alone neither piece matches the arc primitive; decompose joins them into one run that
    does, and learn adds it as an instance."""
    lib = Library()
    for i in range(3):
        lib.learn(synthetic_demo(f"d{i}", "reach", ["arc"], seed=i))
    (arc,) = motions(lib)
    demo = stopped_arc_demo()
    pieces = [s for s in lib.segments(demo) if not s.still]
    assert len(pieces) == 2
    assert all(lib.best_match(s)[1] > arc.threshold(lib.prior_spread()) for s in pieces)
    runs = [r for r in lib.decompose(demo) if not r.segment.still]
    assert [(r.primitive, r.pieces) for r in runs] == [(arc.id, 2)]
    assert runs[0].distance < runs[0].threshold
    changes = motion_changes(lib.learn(demo))
    assert [c.kind for c in changes] == ["instance"] and "of 2 pieces" in changes[0].reason
    assert len(arc.instances) == 4


def test_a_hold_neither_moves_nor_turns_the_tool() -> None:
    n = 500
    rng = np.random.default_rng(5)
    pos = np.tile([0.01, 0.02, 0.03], (n, 1)) + 2e-4 * rng.standard_normal((n, 3))  # tremor
    grip = np.zeros(n)
    force = np.zeros((n, 3))

    def turning(deg: float) -> np.ndarray:  # wxyz, about z, from 0 to `deg` over the samples
        half = np.radians(np.linspace(0.0, deg, n)) / 2
        return np.column_stack([np.cos(half), np.zeros(n), np.zeros(n), np.sin(half)])

    assert is_still(ArmTrack(pos, turning(0.5), force, grip), 0, n - 1)  # tremor, no turn
    assert is_still(ArmTrack(pos, turning(9.0), force, grip), 0, n - 1)
    # the jaws turned in place to aim them: a motion, though the tip did not move
    assert not is_still(ArmTrack(pos, turning(11.0), force, grip), 0, n - 1)
    assert not is_still(ArmTrack(pos, turning(45.0), force, grip), 0, n - 1)
    moved = pos + np.linspace(0, 1, n)[:, None] * [0.004, 0.0, 0.0]  # 4 mm slide
    assert not is_still(ArmTrack(moved, turning(0.0), force, grip), 0, n - 1)
    t = np.arange(n) * 0.002
    assert hold_state(t, ArmTrack(pos, turning(0.0), force, grip), np.ones(n, bool), 0, n - 1) == (
        True,
        True,
        False,
    )
    # held still while pulling at 1.5 N (tightening): a loaded hold, another primitive
    pulling = np.tile([1.5, 0.0, 0.0], (n, 1)) + 0.05 * rng.standard_normal((n, 3))
    assert hold_state(
        t, ArmTrack(pos, turning(0.0), pulling, grip), np.ones(n, bool), 0, n - 1
    ) == (
        True,
        True,
        True,
    )
    slack, loaded = (
        describe_segment(t, pos, turning(0.0), f, (True, True), still=True, loaded=ld)
        for f, ld in ((force, False), (pulling, True))
    )
    assert curve_distance(slack, slack) == 0.0 and curve_distance(loaded, loaded) == 0.0
    assert curve_distance(slack, loaded) == np.inf
    assert (
        hold_state(t, ArmTrack(pos, turning(45.0), force, grip), np.ones(n, bool), 0, n - 1) is None
    )
