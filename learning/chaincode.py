"""3D chain codes of curves on a cubic lattice: Freeman's absolute 26-direction code and
Bribiesca's orthogonal relative code.

Lattice: the curve's bounding box is centred in a cube of `cells`^3 voxels whose edge is the box's
longest side / `cells` (cubic voxels, so shapes are not stretched). Centring makes every lattice
rotation about the box centre map voxels onto voxels, which the rotation invariance needs.

Two traversals of the same densely sampled curve:
- `lattice_path`: voxels of samples spaced `step_cells` voxel edges apart (< 1, so consecutive
  voxels are 26-neighbours), with repeats and one-voxel back-and-forth spikes removed. Freeman's
  code is taken on this path.
- `orthogonal_path`: every voxel the curve passes through, in the order it crosses the faces
  (6-neighbours). Bribiesca's code is taken on this one. Refining the 26-path into unit steps
  instead would need a fixed axis order for diagonal steps, which a rotation changes, and would
  break the invariance; the face-crossing order is a property of the curve and rotates with it.

Bribiesca's symbol for step d_k, with support s = d_{k-1} and reference r = the latest earlier
step not parallel to s: 0 if d_k = s, 1 if r x s, 2 if r, 3 if -(r x s), 4 if -r. Until the
first turn there is no reference; the first turn is written as 2 (it only fixes the frame, which
`BribiescaCode` stores for decoding). Proper rotations keep cross products, so the symbols are
invariant under the 24 lattice rotations and translations; a mirror swaps 1 and 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from learning.exceptions import ChainCodeError, TrajectoryError

LATTICE_CELLS = 30  # voxels along the longest side of the bounding box
STEP_CELLS = 0.5  # sample spacing of the 26-connected traversal, voxel edges
DENSE_STEP_CELLS = 0.125  # sample spacing of the face-crossing traversal, voxel edges

# The 26 Freeman directions: offsets in {-1, 0, 1}^3 without 0, in lexicographic order.
DIRECTIONS = np.array(
    [
        (i, j, k)
        for i in (-1, 0, 1)
        for j in (-1, 0, 1)
        for k in (-1, 0, 1)
        if (i, j, k) != (0, 0, 0)
    ]
)
_CODE_OF = {tuple(d): c for c, d in enumerate(DIRECTIONS)}


@dataclass(frozen=True)
class Lattice:
    """Maps points to lattice coordinates: q = (p - centre) / cell + cells / 2 (voxel edges)."""

    centre: np.ndarray
    cell: float
    cells: int

    def coordinates(self, points: npt.ArrayLike) -> np.ndarray:
        """(M, 3) continuous lattice coordinates of (M, 3) points, in voxel edges."""
        return (np.asarray(points, dtype=np.float64) - self.centre) / self.cell + self.cells / 2

    def voxels(self, points: npt.ArrayLike) -> np.ndarray:
        """(M, 3) int voxel indices in [0, cells - 1]."""
        q = np.floor(self.coordinates(points))
        return np.clip(q, 0, self.cells - 1).astype(np.int64)

    def centres(self, voxels: npt.ArrayLike) -> np.ndarray:
        """(M, 3) points at the centres of integer voxels, unit of the points."""
        return (
            np.asarray(voxels, dtype=np.float64) + 0.5 - self.cells / 2
        ) * self.cell + self.centre


def fit_lattice(points: npt.ArrayLike, *, cells: int = LATTICE_CELLS) -> Lattice:
    """The cubic lattice of `cells`^3 voxels around the bounding box of (M, 3) points."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 2:
        raise TrajectoryError(f"points must be (M >= 2, 3), got shape {arr.shape}")
    if cells < 2:
        raise TrajectoryError(f"cells must be >= 2, got {cells}")
    lo, hi = arr.min(axis=0), arr.max(axis=0)
    extent = float(np.max(hi - lo))
    if extent <= 0:
        raise TrajectoryError("points span a zero-size bounding box")
    return Lattice(centre=(lo + hi) / 2, cell=extent / cells, cells=cells)


def _drop_repeats(cells: np.ndarray) -> np.ndarray:
    keep = np.concatenate([[True], np.any(cells[1:] != cells[:-1], axis=1)])
    return cells[keep]


def _drop_spikes(cells: np.ndarray) -> np.ndarray:
    """Removes A, B, A back-and-forth (to A) until none is left; repeats must be gone already."""
    while len(cells) >= 3:
        spike = np.all(cells[2:] == cells[:-2], axis=1)
        if not spike.any():
            break
        first = np.flatnonzero(spike)
        # Drop B and the second A of non-overlapping spikes, leftmost first.
        chosen = first[np.concatenate([[True], np.diff(first) > 2])]
        drop = np.zeros(len(cells), dtype=bool)
        drop[chosen + 1] = True
        drop[chosen + 2] = True
        cells = cells[~drop]
    return cells


def lattice_path(lattice: Lattice, samples: npt.ArrayLike) -> np.ndarray:
    """(K, 3) 26-connected voxel path of a curve sampled finer than one voxel edge.

    Args:
        lattice: from fit_lattice.
        samples: (M, 3) curve points spaced at most 1 voxel edge (e.g. STEP_CELLS) apart.

    Raises:
        ChainCodeError: two consecutive samples more than one voxel apart along an axis.
    """
    cells = _drop_spikes(_drop_repeats(lattice.voxels(samples)))
    if len(cells) > 1 and np.abs(np.diff(cells, axis=0)).max() > 1:
        raise ChainCodeError("samples are more than one voxel edge apart; sample the curve finer")
    return cells


def orthogonal_path(lattice: Lattice, samples: npt.ArrayLike) -> np.ndarray:
    """(K, 3) 6-connected voxel path: the voxels a curve crosses, in face-crossing order.

    Args:
        lattice: from fit_lattice.
        samples: (M, 3) curve points spaced less than 1 voxel edge apart; where one step crosses
            several faces, the straight chord between the samples orders them.
    """
    q = lattice.coordinates(samples)
    vox = np.clip(np.floor(q), 0, lattice.cells - 1).astype(np.int64)
    dv = np.diff(vox, axis=0)
    if len(dv) and np.abs(dv).max() > 1:
        raise ChainCodeError("samples are more than one voxel edge apart; sample the curve finer")
    moved = np.count_nonzero(dv, axis=1)
    # Crossing fraction of each axis along each chord (inf where that axis does not change).
    boundary = np.maximum(vox[:-1], vox[1:]).astype(np.float64)
    dq = np.diff(q, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(dv != 0, (boundary - q[:-1]) / dq, np.inf)
    order = np.argsort(frac, axis=1)
    out = [vox[:1]]
    steps = np.zeros((int(moved.sum()), 3), dtype=np.int64)
    owner = np.repeat(np.arange(len(dv)), moved)
    rank = np.arange(len(owner)) - np.repeat(np.cumsum(moved) - moved, moved)
    axis = order[owner, rank]
    steps[np.arange(len(steps)), axis] = dv[owner, axis]
    out.append(vox[0] + np.cumsum(steps, axis=0))
    return _drop_spikes(_drop_repeats(np.concatenate(out)))


def freeman_encode(path: npt.ArrayLike) -> np.ndarray:
    """(K - 1,) Freeman codes 0..25 (indices into DIRECTIONS) of a 26-connected (K, 3) path."""
    cells = np.asarray(path, dtype=np.int64)
    steps = np.diff(cells, axis=0)
    if len(steps) and (np.abs(steps).max() > 1 or np.any(np.all(steps == 0, axis=1))):
        raise ChainCodeError("path is not 26-connected without repeats")
    index = (steps[:, 0] + 1) * 9 + (steps[:, 1] + 1) * 3 + (steps[:, 2] + 1)
    return (index - (index > 13)).astype(np.int64)  # 13 would be (0, 0, 0)


def freeman_decode(start: npt.ArrayLike, codes: npt.ArrayLike) -> np.ndarray:
    """(K, 3) voxels from a start voxel (3,) and (K - 1,) Freeman codes."""
    c = np.asarray(codes, dtype=np.int64)
    if c.size and (c.min() < 0 or c.max() > 25):
        raise ChainCodeError(f"Freeman codes must be 0..25, got {c.min()}..{c.max()}")
    start_arr = np.asarray(start, dtype=np.int64).reshape(1, 3)
    return np.concatenate([start_arr, start_arr + np.cumsum(DIRECTIONS[c], axis=0)])


@dataclass(frozen=True)
class BribiescaCode:
    """Bribiesca's orthogonal change chain code with what decoding needs.

    Attributes:
        start: (3,) first voxel.
        first_step: (3,) unit step of the first move (zeros for a one-voxel path).
        first_turn: (3,) unit step of the first turn (zeros for a straight path).
        symbols: (K - 2,) symbols 0..4 for steps 2..K-1; rotation- and translation-invariant.
    """

    start: np.ndarray
    first_step: np.ndarray
    first_turn: np.ndarray
    symbols: np.ndarray


def bribiesca_encode(path: npt.ArrayLike) -> BribiescaCode:
    """Encodes a 6-connected (K, 3) voxel path without reversals (see the module docstring)."""
    cells = np.asarray(path, dtype=np.int64)
    steps = np.diff(cells, axis=0)
    zero = np.zeros(3, dtype=np.int64)
    if len(steps) and np.any(np.abs(steps).sum(axis=1) != 1):
        raise ChainCodeError("path is not made of unit orthogonal steps (6-connected)")
    if len(steps) < 2:
        return BribiescaCode(cells[0], steps[0] if len(steps) else zero, zero, np.zeros(0, int))
    prev, cur = steps[:-1], steps[1:]
    if np.any(np.all(cur == -prev, axis=1)):
        raise ChainCodeError("path reverses on itself; Bribiesca's code has no symbol for that")
    turn = np.any(cur != prev, axis=1)
    # Reference of step k: the support of the latest turn before k (the step turned away from).
    turn_at = np.flatnonzero(turn)
    last_turn = np.maximum.accumulate(np.where(turn, np.arange(len(cur)), -1))
    ref_index = np.concatenate([[-1], last_turn[:-1]])  # latest turn strictly before step k
    ref = np.where((ref_index >= 0)[:, None], prev[np.maximum(ref_index, 0)], 0)
    cross = np.cross(ref, prev)
    symbols = np.select(
        [
            ~turn,
            np.all(cur == cross, axis=1),
            np.all(cur == ref, axis=1),
            np.all(cur == -cross, axis=1),
            np.all(cur == -ref, axis=1),
        ],
        [0, 1, 2, 3, 4],
        default=2,  # the first turn: no reference yet
    )
    first_turn = cur[turn_at[0]] if turn_at.size else zero
    return BribiescaCode(cells[0], steps[0], first_turn, symbols.astype(np.int64))


def bribiesca_decode(code: BribiescaCode) -> np.ndarray:
    """(K, 3) voxels of a BribiescaCode (the inverse of bribiesca_encode)."""
    sym = np.asarray(code.symbols, dtype=np.int64)
    if sym.size and (sym.min() < 0 or sym.max() > 4):
        raise ChainCodeError(f"Bribiesca symbols must be 0..4, got {sym.min()}..{sym.max()}")
    start = np.asarray(code.start, dtype=np.int64)
    step = np.asarray(code.first_step, dtype=np.int64)
    if not step.any():
        return start[None, :]
    steps = [step]
    ref: np.ndarray | None = None
    for s in sym:  # each step depends on the previous two: inherently sequential
        support = steps[-1]
        if s == 0:
            nxt = support
        elif ref is None:
            nxt = np.asarray(code.first_turn, dtype=np.int64)
        else:
            cross = np.cross(ref, support)
            nxt = [cross, ref, -cross, -ref][s - 1]
        if s != 0:
            ref = support
        steps.append(nxt)
    return np.concatenate([start[None, :], start + np.cumsum(steps, axis=0)])
