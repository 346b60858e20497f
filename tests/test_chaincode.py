"""Chain codes on the cubic lattice: connectivity, round trips, rotation invariance."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from learning import chaincode as cc
from learning.exceptions import ChainCodeError
from learning.splines import fit_spline


def _curve(n: int = 200) -> np.ndarray:
    """A knotted, deliberately asymmetric closed-ish 3D curve (no samples on voxel faces)."""
    t = np.linspace(0, 2 * np.pi, n)
    return np.column_stack(
        [
            np.sin(t) + 2 * np.sin(2 * t) + 0.1 * t,
            np.cos(t) - 2 * np.cos(2 * t),
            -np.sin(3 * t) + 0.05 * t * t,
        ]
    )


def _paths(points: np.ndarray, cells: int = cc.LATTICE_CELLS) -> tuple[np.ndarray, np.ndarray]:
    spline = fit_spline(points)
    lattice = cc.fit_lattice(points, cells=cells)
    span = spline.x[-1]

    def sampled(step: float) -> np.ndarray:
        return spline(np.linspace(0, span, int(np.ceil(span / (lattice.cell * step))) + 1))

    return (
        cc.lattice_path(lattice, sampled(cc.STEP_CELLS)),
        cc.orthogonal_path(lattice, sampled(cc.DENSE_STEP_CELLS)),
    )


def _lattice_rotations() -> list[np.ndarray]:
    mats = [
        np.array(perm, dtype=float) * np.array(signs)[:, None]
        for perm in itertools.permutations(np.eye(3))
        for signs in itertools.product((1.0, -1.0), repeat=3)
    ]
    return [m for m in mats if np.linalg.det(m) > 0]


def test_lattice_path_is_26_connected_without_repeats_inside_the_lattice() -> None:
    path, ortho = _paths(_curve())
    steps = np.abs(np.diff(path, axis=0))
    assert steps.max() == 1 and np.all(steps.sum(axis=1) >= 1)
    assert not np.any(np.all(path[2:] == path[:-2], axis=1))  # no back-and-forth spikes
    assert (np.abs(np.diff(path, axis=0)).sum(axis=1) > 1).any()  # diagonal moves are used
    assert path.min() >= 0 and path.max() <= cc.LATTICE_CELLS - 1
    assert np.all(np.abs(np.diff(ortho, axis=0)).sum(axis=1) == 1)  # 6-connected
    assert ortho.max(axis=0).max() == cc.LATTICE_CELLS - 1  # the longest side spans the lattice


def test_freeman_round_trip_and_alphabet() -> None:
    path, _ = _paths(_curve())
    codes = cc.freeman_encode(path)
    assert codes.min() >= 0 and codes.max() <= 25
    np.testing.assert_array_equal(cc.freeman_decode(path[0], codes), path)
    all_dirs = np.concatenate([[[0, 0, 0]], np.cumsum(cc.DIRECTIONS, axis=0)])
    np.testing.assert_array_equal(cc.freeman_encode(all_dirs), np.arange(26))


def test_bribiesca_round_trip() -> None:
    _, ortho = _paths(_curve())
    code = cc.bribiesca_encode(ortho)
    assert set(np.unique(code.symbols)) <= {0, 1, 2, 3, 4}
    np.testing.assert_array_equal(cc.bribiesca_decode(code), ortho)


def test_bribiesca_symbols_of_a_known_path() -> None:
    # x, x, y (first turn), z, -y, -z ... checked by hand against the definitions.
    steps = np.array([[1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, -1, 0], [-1, 0, 0]])
    path = np.concatenate([[[0, 0, 0]], np.cumsum(steps, axis=0)])
    code = cc.bribiesca_encode(path)
    # y after x: first turn -> 2; z after (r=x, s=y): x cross y = z -> 1;
    # -y after (r=y, s=z): -r -> 4; -x after (r=z, s=-y): z cross -y = x, so -x is 3.
    np.testing.assert_array_equal(code.symbols, [0, 2, 1, 4, 3])


def test_bribiesca_code_is_invariant_under_the_24_rotations_and_translation() -> None:
    pts = _curve()
    reference = cc.bribiesca_encode(_paths(pts)[1]).symbols
    rotations = _lattice_rotations()
    assert len(rotations) == 24
    for k, rot in enumerate(rotations):
        moved = pts @ rot.T + np.array([3.0, -7.0, 0.5]) * (k + 1)
        symbols = cc.bribiesca_encode(_paths(moved)[1]).symbols
        np.testing.assert_array_equal(symbols, reference, err_msg=f"rotation {k}:\n{rot}")


def test_mirror_swaps_bribiesca_symbols_one_and_three() -> None:
    pts = _curve()
    reference = cc.bribiesca_encode(_paths(pts)[1]).symbols
    mirrored = cc.bribiesca_encode(_paths(pts * np.array([-1.0, 1.0, 1.0]))[1]).symbols
    swap = np.array([0, 3, 2, 1, 4])
    np.testing.assert_array_equal(mirrored, swap[reference])


def test_invalid_paths_are_refused() -> None:
    with pytest.raises(ChainCodeError, match="26-connected"):
        cc.freeman_encode(np.array([[0, 0, 0], [2, 0, 0]]))
    with pytest.raises(ChainCodeError, match="reverses"):
        cc.bribiesca_encode(np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0]]))
    with pytest.raises(ChainCodeError, match="0..25"):
        cc.freeman_decode([0, 0, 0], [26])
