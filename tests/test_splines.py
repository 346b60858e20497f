"""Splines, curvature, torsion and Frenet frames against closed forms."""

from __future__ import annotations

import numpy as np

from learning.splines import fit_spline, frames


def _interior(n: int, fraction: float = 0.1) -> slice:
    return slice(int(n * fraction), int(n * (1 - fraction)))


def test_helix_curvature_and_torsion_match_closed_form() -> None:
    a, b = 0.02, 0.005  # m: radius and pitch / (2 pi)
    phi = np.linspace(0.0, 6 * np.pi, 400)  # uniform in phi is uniform in arc length
    spline = fit_spline(np.column_stack([a * np.cos(phi), a * np.sin(phi), b * phi]))
    fr = frames(spline, np.linspace(spline.x[0], spline.x[-1], 4000))
    inner = _interior(4000)
    kappa, tau = a / (a**2 + b**2), b / (a**2 + b**2)
    assert np.max(np.abs(fr.curvature[inner] / kappa - 1)) < 1e-3
    assert np.max(np.abs(fr.torsion[inner] / tau - 1)) < 1e-3
    # The trihedron is orthonormal and right-handed.
    np.testing.assert_allclose(np.cross(fr.tangent, fr.normal), fr.binormal, atol=1e-12)
    np.testing.assert_allclose(np.sum(fr.tangent * fr.normal, axis=1), 0, atol=1e-9)
    # The helix's normal points at its axis.
    towards_axis = -fr.points[inner, :2] / np.linalg.norm(fr.points[inner, :2], axis=1)[:, None]
    np.testing.assert_allclose(fr.normal[inner, :2], towards_axis, atol=1e-3)


def test_circle_has_curvature_one_over_radius_and_no_torsion() -> None:
    radius = 0.03
    phi = np.linspace(0.0, 2 * np.pi, 300)
    pts = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.full_like(phi, 0.1)])
    spline = fit_spline(pts)
    fr = frames(spline, np.linspace(spline.x[0], spline.x[-1], 2000))
    inner = _interior(2000)
    assert np.max(np.abs(fr.curvature[inner] * radius - 1)) < 1e-4
    assert np.max(np.abs(fr.torsion[inner])) < 1e-6
    assert not fr.straight[inner].any()


def test_straight_line_is_flagged_with_zero_torsion_and_a_steady_normal() -> None:
    s = np.linspace(0.0, 1.0, 50)
    direction = np.array([1.0, 2.0, -2.0]) / 3.0
    spline = fit_spline(s[:, None] * direction + np.array([0.1, 0.2, 0.3]))
    fr = frames(spline, np.linspace(0, spline.x[-1], 500))
    assert fr.straight.all()
    assert np.max(fr.curvature) < 1e-9
    assert np.all(fr.torsion == 0.0)
    np.testing.assert_allclose(fr.tangent, np.broadcast_to(direction, (500, 3)), atol=1e-12)
    np.testing.assert_allclose(fr.normal @ direction, 0.0, atol=1e-12)
    np.testing.assert_allclose(fr.normal, np.broadcast_to(fr.normal[0], (500, 3)), atol=1e-12)


def test_normal_stays_continuous_through_an_inflection() -> None:
    x = np.linspace(0.0, 2 * np.pi, 600)  # y = sin x: curvature changes sign at x = pi
    spline = fit_spline(np.column_stack([x, np.sin(x), np.zeros_like(x)]))
    fr = frames(spline, np.linspace(spline.x[0], spline.x[-1], 3000))
    inner = _interior(3000)
    turn = np.sum(fr.normal[1:] * fr.normal[:-1], axis=1)
    assert turn.min() > 0.99  # no flip between consecutive samples anywhere
    xs = fr.points[inner, 0]
    closed_form = -np.sin(xs) / (1 + np.cos(xs) ** 2) ** 1.5
    signed = fr.signed_curvature[inner]
    sign = np.sign(signed[np.argmax(np.abs(signed))] / closed_form[np.argmax(np.abs(signed))])
    np.testing.assert_allclose(sign * signed, closed_form, atol=2e-3)
    assert np.all(fr.curvature >= 0)


def test_straight_stretch_between_arcs_carries_the_normal() -> None:
    phi = np.linspace(0, np.pi / 2, 60)
    arc1 = np.column_stack([np.cos(phi) - 1, np.sin(phi), 0 * phi])[::-1]  # ends at (0, 0)
    line = np.column_stack([np.zeros(80), np.linspace(-0.05, -2, 80), np.zeros(80)])
    pts = np.concatenate([arc1, line])
    spline = fit_spline(pts)
    fr = frames(spline, np.linspace(spline.x[0], spline.x[-1], 3000), straight_tol=1e-3)
    assert fr.straight.any() and not fr.straight.all()
    assert np.all(fr.torsion[fr.straight] == 0.0)
    turn = np.sum(fr.normal[1:] * fr.normal[:-1], axis=1)
    assert turn.min() > 0.99
    np.testing.assert_allclose(np.sum(fr.normal * fr.tangent, axis=1), 0.0, atol=1e-9)
