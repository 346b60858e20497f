"""Phantom devices: sources, tremor in its band, refusal of non-finite readings."""

from __future__ import annotations

import numpy as np
import pytest

from workcell.exceptions import InputError
from workcell.phantom import (
    PHANTOM_HZ,
    InteractiveSource,
    PhantomDevice,
    PhantomSample,
    ReplaySource,
    ScriptedSource,
    Tremor,
)


def _still(t: float) -> PhantomSample:
    return PhantomSample(np.array([0.01, 0.0, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]))


def test_tremor_lies_in_the_8_to_12_hz_band_with_the_set_rms() -> None:
    tremor = Tremor(amplitude_m=0.0004, seed=5)
    t = np.arange(0, 8.0, 1 / PHANTOM_HZ)
    x = np.array([tremor.offset(ti) for ti in t])
    assert np.sqrt(np.mean(x**2, axis=0)) == pytest.approx([0.0004] * 3, rel=0.1)
    spectrum = np.abs(np.fft.rfft(x, axis=0)) ** 2
    freqs = np.fft.rfftfreq(len(t), 1 / PHANTOM_HZ)
    in_band = (freqs >= 7.5) & (freqs <= 12.5)
    assert spectrum[in_band].sum() / spectrum.sum() > 0.99


def test_tremor_is_reproducible_from_its_seed() -> None:
    a, b, c = Tremor(0.0003, seed=1), Tremor(0.0003, seed=1), Tremor(0.0003, seed=2)
    assert np.array_equal(a.offset(0.123), b.offset(0.123))
    assert not np.allclose(a.offset(0.123), c.offset(0.123))


def test_negative_tremor_amplitude_is_refused() -> None:
    with pytest.raises(InputError, match="-1"):
        Tremor(amplitude_m=-1)


def test_device_adds_tremor_to_a_scripted_source() -> None:
    device = PhantomDevice(ScriptedSource(_still), tremor=Tremor(0.0003, seed=0))
    readings = np.array([device.read(k / PHANTOM_HZ).position for k in range(1000)])
    assert np.std(readings[:, 0]) == pytest.approx(0.0003, rel=0.25)
    assert np.mean(readings[:, 0]) == pytest.approx(0.01, abs=1e-4)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_reading_is_replaced_by_the_last_good_one_and_reported(bad: float) -> None:
    source = InteractiveSource()
    device = PhantomDevice(source)
    source.push([0.01, 0.02, 0.03], [1, 0, 0, 0], button=True)
    good = device.read(0.0)
    source.push([bad, 0.0, 0.0], [1, 0, 0, 0])
    held = device.read(0.001)
    assert held is good
    assert len(device.events) == 1 and device.events[0].kind == "non_finite_input"
    assert "position" in device.events[0].detail


def test_no_reading_before_the_first_good_one() -> None:
    source = InteractiveSource()
    source.push([np.nan] * 3, [1, 0, 0, 0])
    assert PhantomDevice(source).read(0.0) is None


def test_replay_source_returns_the_recorded_rows_exactly() -> None:
    t = np.arange(5) / PHANTOM_HZ
    rows = np.random.default_rng(0).standard_normal((5, 9))
    source = ReplaySource(t, rows)
    for k in range(5):
        np.testing.assert_array_equal(source.read(t[k]).as_row()[:7], rows[k, :7])
    np.testing.assert_array_equal(source.read(10.0).position, rows[-1, :3])  # held after end


def test_unit_quaternions_pass_through_bit_identical() -> None:
    q = np.array([0.3, 0.5, 0.1, 0.0])
    q = q / np.linalg.norm(q)
    device = PhantomDevice(ScriptedSource(lambda t: PhantomSample(np.zeros(3), q)))
    assert np.array_equal(device.read(0.0).quat, q)
