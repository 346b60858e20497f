"""Knots in the suture thread: a knot check on any polyline (the thread closed through the pad).

The knot check closes the open thread through the pad (both ends straight down to a plane below
it, joined there): the pad is impenetrable to the thread, so this closure cannot interleave with
the part above it, and a knot in the thread is a knot in the closed curve. The closed curve is
then classified by its knot determinant |Alexander polynomial at t = -1|, computed from the
crossings of a generic planar projection: 1 for the unknot, 3 for a trefoil (an overhand knot,
one throw), 7 for a 5_2 knot (a double overhand, two throws). The determinant does not depend on
the projection, which the tests check; a result other than 1 proves the curve is knotted (a few
knots have determinant 1, none of the ones a throw makes).

Everything is in the world frame (z up, origin at the centre of the pad's top surface), metres.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from workcell.exact import dot, norm

CLOSURE_DEPTH = 0.05  # m below the pad where the closure joins the two ends
PROJECTIONS = (  # generic viewing directions (not along any axis or the closure's verticals)
    (0.21, 0.13, 0.97),
    (-0.33, 0.27, 0.90),
    (0.12, -0.41, 0.90),
)


def close_through_pad(nodes: npt.ArrayLike, *, depth: float = CLOSURE_DEPTH) -> np.ndarray:
    """The thread closed into a loop below the pad: (N + 2, 3) metres, last point joins the first.

    nodes: (N, 3) thread polyline, metres, world frame (z = 0 is the pad's top surface).
    """
    p = np.asarray(nodes, dtype=float)
    below_last = [p[-1, 0], p[-1, 1], -depth]
    below_first = [p[0, 0], p[0, 1], -depth]
    return np.vstack([p, below_last, below_first])


def _crossings(loop: np.ndarray, view: np.ndarray) -> list[tuple[float, float]]:
    """(under position, over position) along the closed polygon for each projected crossing.

    Positions are segment index + fraction along it.
    """
    view = view / norm(view)
    e1 = np.cross(view, [1.0, 0.0, 0.0])
    e1 /= norm(e1)
    e2 = np.cross(view, e1)
    xy = np.column_stack([dot(loop, e1), dot(loop, e2)])
    height = dot(loop, view)
    a, b = xy, np.roll(xy, -1, axis=0)
    ha, hb = height, np.roll(height, -1)
    d = b - a
    n = len(loop)
    out = []
    for i in range(n):
        j = np.arange(i + 2, n)
        if i == 0:
            j = j[j != n - 1]  # the last segment shares the first point
        if not len(j):
            continue
        den = d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]
        w = a[j] - a[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (w[:, 0] * d[j, 1] - w[:, 1] * d[j, 0]) / den
            t = (w[:, 0] * d[i, 1] - w[:, 1] * d[i, 0]) / den
        hit = (np.abs(den) > 1e-18) & (s > 0) & (s < 1) & (t > 0) & (t < 1)
        for k in np.flatnonzero(hit):
            zi = ha[i] + s[k] * (hb[i] - ha[i])
            zj = ha[j[k]] + t[k] * (hb[j[k]] - ha[j[k]])
            pi, pj = i + s[k], j[k] + t[k]
            out.append((pi, pj) if zi < zj else (pj, pi))
    return out


def knot_determinant(loop: npt.ArrayLike, *, view: npt.ArrayLike = PROJECTIONS[0]) -> int:
    """|Alexander polynomial at -1| of a closed polygon (1 for the unknot, 3 trefoil, 7 for 5_2).

    loop: (N, 3) vertices of a closed polygon (the last joins the first), any units.
    view: projection direction; any generic one gives the same value.
    """
    crossings = _crossings(np.asarray(loop, dtype=float), np.asarray(view, dtype=float))
    n = len(crossings)
    if n < 3:
        return 1  # fewer than three crossings: always the unknot
    under = np.array([c[0] for c in crossings])
    order = np.argsort(under)
    under_sorted = under[order]
    # arc k runs from undercrossing k-1 to undercrossing k (in order along the curve)
    matrix = np.zeros((n, n))
    for row, c in enumerate(order):
        over_arc = int(np.searchsorted(under_sorted, crossings[c][1])) % n
        matrix[row, over_arc] += 2.0
        matrix[row, row] -= 1.0  # the under-arc ending here
        matrix[row, (row + 1) % n] -= 1.0  # the under-arc starting here
    return round(abs(np.linalg.det(matrix[1:, 1:])))


def thread_is_knotted(nodes: npt.ArrayLike) -> bool:
    """Whether the open thread (N, 3) m, anchor first, holds a knot: closed through the pad,
    its knot determinant is other than 1 (the same in every projection of PROJECTIONS)."""
    loop = close_through_pad(nodes)
    values = {knot_determinant(loop, view=v) for v in PROJECTIONS}
    return min(values) > 1


THREADED_ABOVE = 0.008  # m up the jaw axis past the jaw pivot where the stripped tail leaves it
THREADED_RISE = 0.05  # m it then rises before it is led away and closed through the pad
THREADED_AWAY = 0.3  # m it is led away from the stitch, horizontally


def threaded_determinant(
    nodes: npt.ArrayLike, held: int, pivot: npt.ArrayLike, axis: npt.ArrayLike
) -> int:
    """The knot determinant the thread would have if the loops round a pair of jaws were
    stripped off them onto the tail the jaws hold: 3 when one throw would tie, 1 when the tail
    is not through the loops.

    The thread (N, 3) m, anchor first, is cut after bead `held` (the held bead furthest along
    it) and led from there along the jaw axis (`pivot` (3,) m, `axis` (3,) unit toward the jaw
    ends) up through everything round the jaws, THREADED_ABOVE m past the pivot, then straight
    up THREADED_RISE m and THREADED_AWAY m horizontally away from the anchor, above all the
    rest, and closed through the pad (`close_through_pad`). That is the path the tail takes
    through the loops when they slide off the jaw ends. The smallest value over PROJECTIONS.
    """
    p = np.asarray(nodes, dtype=float)
    c = np.asarray(pivot, dtype=float)
    z = np.asarray(axis, dtype=float)
    on_axis = c + float(dot(p[held] - c, z)) * z
    top = c - THREADED_ABOVE * z
    risen = top + [0.0, 0.0, THREADED_RISE]
    away = c - p[0]
    away[2] = 0.0
    away /= max(float(norm(away)), 1e-12)
    curve = np.vstack([p[: held + 1], on_axis, top, risen, risen + THREADED_AWAY * away])
    loop = close_through_pad(curve)
    return min(knot_determinant(loop, view=v) for v in PROJECTIONS)
