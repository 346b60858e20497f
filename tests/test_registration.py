"""Registration of matched points: the casadi NLP against the closed form (Kabsch / Umeyama)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from learning import registration
from learning.registration import Registration, RegistrationError, closed_form, register


def case(seed: int, *, planar: bool, scale: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    a = rng.normal(0.0, 0.05, (300, 3))
    if planar:
        a[:, 2] = 0.0
    rot = Rotation.random(random_state=seed).as_matrix()
    b = scale * a @ rot.T + rng.normal(0.0, 0.5, 3) + rng.normal(0.0, 0.002, a.shape)
    return a, b


@pytest.mark.parametrize("with_scale", [False, True])
def test_nlp_reaches_the_closed_form_rmsd(with_scale: bool) -> None:
    rng = np.random.default_rng(0)
    for seed in range(12):
        a, b = case(seed, planar=seed % 3 == 0, scale=rng.uniform(0.5, 2.0) if with_scale else 1.0)
        ref = closed_form(a, b, scale=with_scale)
        # from the closed form and from a start 0.5 rad, 1 cm and 10 % away
        off = Rotation.from_rotvec(rng.normal(0.0, 0.3, 3)).as_matrix()
        far = Registration(off @ ref.rotation, ref.translation + 0.01, 1.1 * ref.scale, 0.0, "")
        for initial in (None, far):
            got = register(a, b, scale=with_scale, initial=initial)
            assert got.solver == "ipopt"
            assert abs(got.rmsd - ref.rmsd) < 1e-9
            assert np.linalg.det(got.rotation) == pytest.approx(1.0, abs=1e-9)
            np.testing.assert_allclose(got.rotation, ref.rotation, atol=1e-6)


def test_recovers_an_exact_similarity_transform() -> None:
    a, _ = case(5, planar=False, scale=1.0)
    rot = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    b = 1.3 * a @ rot.T + [0.1, 0.2, -0.3]
    got = register(a, b, scale=True)
    np.testing.assert_allclose(got.rotation, rot, atol=1e-9)
    np.testing.assert_allclose(got.translation, [0.1, 0.2, -0.3], atol=1e-9)
    assert got.scale == pytest.approx(1.3, abs=1e-9)
    assert got.rmsd < 1e-9
    np.testing.assert_allclose(got.apply(a), b, atol=1e-9)


def test_never_returns_a_reflection() -> None:
    """A mirrored planar set fits a reflection exactly; the result must still be a rotation."""
    a, _ = case(6, planar=True, scale=1.0)
    mirror = np.diag([1.0, -1.0, 1.0])
    b = a @ mirror.T
    reflection = Registration(mirror, np.zeros(3), 1.0, 0.0, "")
    for initial in (None, reflection):
        got = register(a, b, initial=initial)
        assert np.linalg.det(got.rotation) == pytest.approx(1.0, abs=1e-9)
        assert got.rmsd < 1e-9  # planar: a rotation by pi about x fits as well
    # a 3D mirrored set: the best rotation is worse than the reflection, still a rotation
    a3, _ = case(7, planar=False, scale=1.0)
    got3 = register(a3, a3 @ mirror.T, initial=reflection)
    assert np.linalg.det(got3.rotation) == pytest.approx(1.0, abs=1e-9)
    assert got3.rmsd == pytest.approx(closed_form(a3, a3 @ mirror.T).rmsd, abs=1e-9)


def test_nlp_is_built_once() -> None:
    a, b = case(8, planar=False, scale=1.0)
    register(a, b)
    before = registration._solver.cache_info()
    for n in (3, 50, 300):
        register(a[:n], b[:n])
    after = registration._solver.cache_info()
    assert after.misses == before.misses and after.hits == before.hits + 3


def test_mismatched_points_are_rejected() -> None:
    with pytest.raises(RegistrationError, match=r"\(5, 3\), \(4, 3\)"):
        register(np.zeros((5, 3)), np.zeros((4, 3)))
