"""Figures of the low-level stage (matplotlib, Agg): per arm, raw and smoothed positions and
forces, the position spline coloured and thickened by curvature and by torsion (as the paper's
figure 4), and the chain code on its lattice.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection  # noqa: E402

from learning.pipeline import ArmLowLevel  # noqa: E402

PANELS = 5


def _raw_vs_smooth(ax: Axes, t: np.ndarray, raw: np.ndarray, smooth: np.ndarray, unit: str) -> None:
    for k, (name, colour) in enumerate(zip("xyz", ("C0", "C1", "C2"), strict=True)):
        ax.plot(t, raw[:, k], color=colour, alpha=0.3, lw=0.8)
        ax.plot(t, smooth[:, k], color=colour, lw=1.5, label=name)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(unit)
    ax.legend(loc="upper right", fontsize=7)


def _coloured_curve(ax: Axes, points: np.ndarray, value: np.ndarray, label: str) -> None:
    """3D polyline coloured and thickened by `value` (clipped at its 95th percentile)."""
    top = float(np.percentile(value, 95)) or 1.0
    scaled = np.clip(value / top, 0.0, 1.0)
    segments = np.stack([points[:-1], points[1:]], axis=1)
    mid = 0.5 * (scaled[:-1] + scaled[1:])
    lines = Line3DCollection(
        segments, cmap="viridis", linewidths=0.5 + 4.0 * mid, norm=plt.Normalize(0, top)
    )
    lines.set_array(0.5 * (value[:-1] + value[1:]))
    ax.add_collection(lines)
    lo, hi = points.min(axis=0), points.max(axis=0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])  # type: ignore[attr-defined]
    plt.colorbar(lines, ax=ax, shrink=0.6, label=label)


def plot_features(
    arms: Mapping[str, tuple[Mapping[str, np.ndarray], ArmLowLevel]], out: str | Path
) -> None:
    """Writes the figure for each arm (one row per arm) to the PNG `out`.

    Args:
        arms: arm name -> (raw inputs with "t", "pos" (N, 3) m, "force" (N, 3) N; its result).
        out: PNG path.
    """
    fig = plt.figure(figsize=(5 * PANELS, 4.5 * len(arms)))
    for row, (name, (raw, res)) in enumerate(arms.items()):
        base = row * PANELS
        ax = fig.add_subplot(len(arms), PANELS, base + 1)
        _raw_vs_smooth(ax, raw["t"], raw["pos"] * 1e3, res.positions * 1e3, "position (mm)")
        ax.set_title(f"{name}: positions, raw (faint) and smoothed")
        ax = fig.add_subplot(len(arms), PANELS, base + 2)
        _raw_vs_smooth(ax, raw["t"], raw["force"], res.forces, "force (N)")
        ax.set_title(f"{name}: forces, raw and smoothed")
        fr = res.position.sample_frames
        pts = fr.points * 1e3
        ax3 = fig.add_subplot(len(arms), PANELS, base + 3, projection="3d")
        _coloured_curve(ax3, pts, fr.curvature, "curvature (1/m)")
        ax3.set_title(f"{name}: spline by curvature (mm)")
        ax3 = fig.add_subplot(len(arms), PANELS, base + 4, projection="3d")
        _coloured_curve(ax3, pts, np.abs(fr.torsion), "|torsion| (1/m)")
        ax3.set_title(f"{name}: spline by |torsion| (mm)")
        ax3 = fig.add_subplot(len(arms), PANELS, base + 5, projection="3d")
        path = res.position.path
        ax3.plot(path[:, 0], path[:, 1], path[:, 2], color="k", lw=0.8)
        ax3.scatter(path[:, 0], path[:, 1], path[:, 2], c=np.arange(len(path)), cmap="plasma", s=8)
        cells = res.position.lattice.cells
        for setter in (ax3.set_xlim, ax3.set_ylim, ax3.set_zlim):
            setter(0, cells)
        ax3.set_title(f"{name}: chain code, {len(path) - 1} steps on {cells}^3 lattice")
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)
