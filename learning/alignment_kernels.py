"""numba kernels of the local alignment of two feature sequences (docs/learning-alignment.md).

Features come as struct-of-arrays, (F, N) C-contiguous, already scaled so that the similarity of
sample i of `x` and sample j of `y` is `1 - sum_f (x[f, i] - y[f, j])^2` (the caller folds the
paper's factor 25 and the channel weights into the scaling). float64 or float32 inputs; the kernels
compute in the input's dtype (float32 scores drift by about 1e-6 relative; fine for ranking).

- `diagonal_runs`: the paper's gap-free variant. Every diagonal j - i = const is a run
  H = max(0, H + s); bands of adjacent diagonals are advanced together (contiguous in y, so the
  inner loop vectorizes) and the bands are spread over the cores with `prange`.
- `gapped_best`: Smith-Waterman with a linear gap cost. Square tiles are swept as a wavefront
  (the tiles of one tile anti-diagonal in parallel); inside a tile the cells of one anti-diagonal
  are independent and contiguous once `y` is reversed, so that loop vectorizes too.
- `gapped_traceback`: the path of one gapped match inside its (small) rectangle, serial.

Indices are never computed as possibly negative offsets (numba then adds wrap-around checks).
Kernels take positional arguments only (numba), hence the PLR0917 exemptions.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

BAND = 512  # diagonals advanced together: state fits in L1 (5 arrays x 512 x 8 bytes)
TILE = 512  # rows and columns of one wavefront tile of the gapped kernel


@njit(cache=True, fastmath=True, inline="always")
def _band(x, y, o0, width, out_score, out_end, out_diag, out_len, slot, locate):  # noqa: PLR0917
    """Best run on the diagonals o0 .. o0 + width - 1 (pairs (k, k + o)) of x (F, n), y (F, m).

    Its end and length only if `locate`: the sweep without them has one select per cell instead
    of four, and only the best band is swept again with them.
    """
    nf = x.shape[0]
    n = x.shape[1]
    m = y.shape[1]
    nd = min(width, m - o0)
    steps = min(n, m - o0)
    h = np.zeros(nd, dtype=x.dtype)
    s = np.empty(nd, dtype=x.dtype)
    best = np.zeros(nd, dtype=x.dtype)
    run = np.zeros(nd, dtype=np.int32)
    best_k = np.zeros(nd, dtype=np.int32)
    best_len = np.zeros(nd, dtype=np.int32)
    zero = h[0] * 0  # 0 in the input dtype (a literal 0.0 would promote float32 to float64)
    one = np.ones(1, dtype=x.dtype)[0]
    for k in range(steps):
        dc = min(nd, m - k - o0)  # diagonals still inside y at step k (non-increasing)
        base = k + o0
        if nf == 2:  # the paper's two angles: similarity fused into the update
            x0 = x[0, k]
            x1 = x[1, k]
            y0 = y[0, base : base + dc]
            y1 = y[1, base : base + dc]
            for d in range(dc):
                t0 = x0 - y0[d]
                t1 = x1 - y1[d]
                s[d] = one - t0 * t0 - t1 * t1
        else:
            for d in range(dc):
                s[d] = 1.0
            for f in range(nf):
                xv = x[f, k]
                yf = y[f, base : base + dc]
                for d in range(dc):
                    t = xv - yf[d]
                    s[d] -= t * t
        if locate:
            for d in range(dc):
                v = h[d] + s[d]
                pos = v > zero
                h[d] = v if pos else zero
                r = run[d] + 1 if pos else 0
                run[d] = r
                better = v > best[d]
                best[d] = v if better else best[d]
                best_k[d] = k if better else best_k[d]
                best_len[d] = r if better else best_len[d]
        else:
            for d in range(dc):
                v = max(h[d] + s[d], zero)
                h[d] = v
                best[d] = max(best[d], v)
    top = 0
    for d in range(nd):
        if best[d] > best[top]:
            top = d
    out_score[slot] = best[top]
    out_end[slot] = best_k[top]
    out_diag[slot] = o0 + top
    out_len[slot] = best_len[top]


@njit(cache=True, parallel=True, fastmath=True)
def diagonal_runs(x, y, chunks):
    """Best gap-free run of x (F, n) against y (F, m).

    Returns:
        (score, end_i, end_j, length): the run covers pairs (end_i - length + 1 + k,
        end_j - length + 1 + k), k < length; score 0 and length 0 if nothing scores > 0.
    """
    n = x.shape[1]
    m = y.shape[1]
    nb_pos = (m + BAND - 1) // BAND  # offsets j - i = 0 .. m - 1
    nb_neg = (n - 1 + BAND - 1) // BAND  # offsets i - j = 1 .. n - 1 (x and y swapped)
    total = nb_pos + nb_neg
    score = np.zeros(total, dtype=x.dtype)
    end = np.zeros(total, dtype=np.int64)
    diag = np.zeros(total, dtype=np.int64)
    length = np.zeros(total, dtype=np.int64)
    # Band b goes to chunk b % chunks: long and short diagonals mix in every chunk.
    for c in prange(chunks):
        for b in range(c, total, chunks):
            if b < nb_pos:
                _band(x, y, b * BAND, BAND, score, end, diag, length, b, False)
            else:
                _band(y, x, 1 + (b - nb_pos) * BAND, BAND, score, end, diag, length, b, False)
    top = 0
    for b in range(total):
        if score[b] > score[top]:
            top = b
    if top < nb_pos:  # the best band again, with ends and lengths
        _band(x, y, top * BAND, BAND, score, end, diag, length, top, True)
    else:
        _band(y, x, 1 + (top - nb_pos) * BAND, BAND, score, end, diag, length, top, True)
    if top < nb_pos:
        end_i = end[top]
        end_j = end[top] + diag[top]
    else:
        end_j = end[top]
        end_i = end[top] + diag[top]
    return float(score[top]), end_i, end_j, length[top]


@njit(cache=True, fastmath=True, inline="always")
def _similarity_antidiagonal(x, yrev, r0, r1, yb, p_lo, p_hi, s):  # noqa: PLR0917
    """s[p - p_lo] = similarity of x[:, r0 + p] and yrev[:, yb + p] for p_lo <= p <= p_hi."""
    cnt = p_hi - p_lo + 1
    for q in range(cnt):
        s[q] = 1.0
    for f in range(x.shape[0]):
        xf = x[f, r0 + p_lo : r0 + p_lo + cnt]
        yf = yrev[f, yb + p_lo : yb + p_lo + cnt]
        for q in range(cnt):
            t = xf[q] - yf[q]
            s[q] -= t * t


@njit(cache=True, fastmath=True, inline="always")
def _tile(x, yrev, gap, r0, r1, c0, c1, top, left, bottom, right, tile_best, slot, locate):  # noqa: PLR0917
    """One wavefront tile: rows r0..r1-1 of x, columns c0..c1-1 of y (yrev = y reversed).

    top[q + 1] = H[r0 - 1, c0 + q] for q = -1 .. C-1, left[p + 1] = H[r0 + p, c0 - 1] for
    p = -1 .. R-1 (index 0 is the corner). Writes bottom[q] = H[r1 - 1, c0 + q] and
    right[p] = H[r0 + p, c1 - 1], and the tile's best (score, i, j) into tile_best[slot]; the
    cell (i, j) only if `locate` (tracking it in the sweep stops the loop from vectorizing, so
    the wavefront runs without it and the best tile is swept again with it).
    """
    nf = x.shape[0]
    m = yrev.shape[1]
    rows = r1 - r0
    cols = c1 - c0
    # Anti-diagonal e lives in buf[e % 3], slot p + 1. Three rows indexed modulo 3 rather than
    # three arrays swapped each step: after a swap LLVM no longer knows they are distinct and
    # the cell loop stays scalar (measured 0.26e9 against 1.28e9 cells/s on one core).
    buf = np.zeros((3, rows + 2), dtype=x.dtype)
    s = np.zeros(rows + 2, dtype=x.dtype)
    best_v = np.zeros(rows, dtype=x.dtype)  # best score in row p of the tile ...
    best_e = np.zeros(rows, dtype=np.int64)  # ... and the anti-diagonal where it is (locate)
    zero = buf[0, 0] * 0
    one = np.ones(1, dtype=x.dtype)[0]
    # Anti-diagonal -1 (row 2) holds the boundary cells (p = -1, q = 0) and (p = 0, q = -1);
    # anti-diagonal -2 (row 1) the corner (p = -1, q = -1).
    buf[1, 0] = top[0]
    buf[2, 0] = top[1]
    buf[2, 1] = left[1]
    for e in range(rows + cols - 1):
        p_lo = max(0, e - cols + 1)
        p_hi = min(rows - 1, e)
        cnt = p_hi - p_lo + 1
        rc = e % 3
        r1_ = (e + 2) % 3  # anti-diagonal e - 1
        r2_ = (e + 1) % 3  # anti-diagonal e - 2
        # y[c0 + e - p] = yrev[yb + p], increasing in p; yb itself may be < 0, yb + p_lo is not
        yb = m - 1 - c0 - e
        d2 = buf[r2_, p_lo : p_lo + cnt]
        u1 = buf[r1_, p_lo : p_lo + cnt]
        l1 = buf[r1_, p_lo + 1 : p_lo + 1 + cnt]
        out = buf[rc, p_lo + 1 : p_lo + 1 + cnt]
        bv = best_v[p_lo : p_lo + cnt]
        if nf == 2:  # the paper's two angles: similarity fused into the cell update
            x0 = x[0, r0 + p_lo : r0 + p_lo + cnt]
            x1 = x[1, r0 + p_lo : r0 + p_lo + cnt]
            y0 = yrev[0, yb + p_lo : yb + p_lo + cnt]
            y1 = yrev[1, yb + p_lo : yb + p_lo + cnt]
            for q in range(cnt):
                t0 = x0[q] - y0[q]
                t1 = x1[q] - y1[q]
                s[q] = one - t0 * t0 - t1 * t1
        else:
            _similarity_antidiagonal(x, yrev, r0, r1, yb, p_lo, p_hi, s)
        if locate:
            for q in range(cnt):
                v = max(d2[q] + s[q], u1[q] - gap, l1[q] - gap, zero)
                out[q] = v
                if v > bv[q]:
                    bv[q] = v
                    best_e[p_lo + q] = e
        else:
            for q in range(cnt):
                v = max(d2[q] + s[q], u1[q] - gap, l1[q] - gap, zero)
                out[q] = v
                bv[q] = max(bv[q], v)  # per-row best, elementwise (a scalar max stays scalar)
        cur = buf[rc]
        if p_hi == rows - 1:
            bottom[e - p_hi] = cur[p_hi + 1]
        if e >= cols - 1:
            right[e - (cols - 1)] = cur[e - (cols - 1) + 1]
        # Boundary cells of anti-diagonal e + 1, read by the next step from this row.
        if e + 1 < cols:
            cur[0] = top[e + 2]
        if e + 1 < rows:
            cur[e + 2] = left[e + 2]
    best = zero
    best_i = -1
    best_j = -1
    for p in range(rows):
        if best_v[p] > best:
            best = best_v[p]
            best_i = r0 + p
            best_j = c0 + best_e[p] - p
    tile_best[slot, 0] = best
    tile_best[slot, 1] = best_i
    tile_best[slot, 2] = best_j


@njit(cache=True, parallel=True, fastmath=True)
def gapped_best(x, yrev, gap):
    """Best local alignment score of x (F, n) and y (F, m) with linear gap cost `gap` (> 0).

    Args:
        x: (F, n) features; yrev: (F, m) the second sequence's features in reverse order.
        gap: score lost per inserted or deleted sample.

    Returns:
        (score, end_i, end_j); (0, -1, -1) if nothing scores > 0.
    """
    n = x.shape[1]
    m = yrev.shape[1]
    tr = (n + TILE - 1) // TILE
    tc = (m + TILE - 1) // TILE
    # rows_h[bi, 1 + j]: H on the last row of tile row bi - 1 (row 0: the zero boundary);
    # cols_h[bj, 1 + i]: H on the last column of tile column bj - 1.
    rows_h = np.zeros((tr + 1, m + 1), dtype=x.dtype)
    cols_h = np.zeros((tc + 1, n + 1), dtype=x.dtype)
    tile_best = np.zeros((tr * tc, 3), dtype=np.float64)
    for wave in range(tr + tc - 1):
        bi_lo = max(0, wave - tc + 1)
        bi_hi = min(tr - 1, wave)
        for bi in prange(bi_lo, bi_hi + 1):
            bj = wave - bi
            r0 = bi * TILE
            r1 = min(n, r0 + TILE)
            c0 = bj * TILE
            c1 = min(m, c0 + TILE)
            # top/left slices include the corner H[r0 - 1, c0 - 1] at index 0.
            top = rows_h[bi, c0 : c1 + 1]
            left = cols_h[bj, r0 : r1 + 1]
            bottom = rows_h[bi + 1, c0 + 1 : c1 + 1]
            right = cols_h[bj + 1, r0 + 1 : r1 + 1]
            _tile(
                x, yrev, gap, r0, r1, c0, c1, top, left, bottom, right, tile_best,
                bi * tc + bj, False,
            )  # fmt: skip
    top_slot = 0
    for k in range(tr * tc):
        if tile_best[k, 0] > tile_best[top_slot, 0]:
            top_slot = k
    if tile_best[top_slot, 0] <= 0:
        return 0.0, -1, -1
    # Sweep the best tile again, locating its best cell; its borders are still in rows_h, cols_h.
    bi = top_slot // tc
    bj = top_slot % tc
    r0 = bi * TILE
    r1 = min(n, r0 + TILE)
    c0 = bj * TILE
    c1 = min(m, c0 + TILE)
    top = rows_h[bi, c0 : c1 + 1]
    left = cols_h[bj, r0 : r1 + 1]
    scratch_b = np.empty(c1 - c0, dtype=x.dtype)
    scratch_r = np.empty(r1 - r0, dtype=x.dtype)
    _tile(x, yrev, gap, r0, r1, c0, c1, top, left, scratch_b, scratch_r, tile_best, top_slot, True)
    return tile_best[top_slot, 0], int(tile_best[top_slot, 1]), int(tile_best[top_slot, 2])


@njit(cache=True)
def gapped_traceback(x, y, gap, i0, i1, j0, j1):  # noqa: PLR0917
    """Local alignment path of x[:, i0:i1] and y[:, j0:j1] ending at its best cell.

    Returns:
        (pairs (K, 2) int64 of (i, j) indices into x and y in increasing order, score).
    """
    nf = x.shape[0]
    rows = i1 - i0
    cols = j1 - j0
    h = np.zeros((2, cols + 1))  # two rows of scores; the moves are kept for the traceback
    move = np.zeros((rows + 1, cols + 1), dtype=np.uint8)  # 0 stop, 1 diag, 2 up, 3 left
    best = 0.0
    bi = 0
    bj = 0
    for p in range(1, rows + 1):
        for q in range(1, cols + 1):
            s = 1.0
            for f in range(nf):
                t = x[f, i0 + p - 1] - y[f, j0 + q - 1]
                s -= t * t
            v = 0.0
            mv = 0
            d = h[0, q - 1] + s
            if d > v:
                v = d
                mv = 1
            u = h[0, q] - gap
            if u > v:
                v = u
                mv = 2
            lf = h[1, q - 1] - gap
            if lf > v:
                v = lf
                mv = 3
            h[1, q] = v
            move[p, q] = mv
            if v > best:
                best = v
                bi = p
                bj = q
        h[0, :] = h[1, :]
    out = np.zeros((rows + cols, 2), dtype=np.int64)
    k = 0
    p = bi
    q = bj
    while p > 0 and q > 0 and move[p, q] != 0:
        mv = move[p, q]
        if mv == 1:
            out[k, 0] = i0 + p - 1
            out[k, 1] = j0 + q - 1
            k += 1
            p -= 1
            q -= 1
        elif mv == 2:
            p -= 1
        else:
            q -= 1
    return out[:k][::-1].copy(), best
