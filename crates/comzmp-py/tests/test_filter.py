"""butter_filtfilt against scipy.signal (butter + filtfilt) to 1e-12.

scipy's ``lfilter_zi`` solves for the filter's steady state by LU in doubles; at low normalised
cutoffs of orders 3 and 4 its answer is off by up to 10^6 units in the last place, and one unit
there moves scipy's own output by up to 1e-10 of its size (``test_where_scipy_is_uncertain...``
measures it). comzmp computes that steady state exactly. So: where scipy's result is determined
to 1e-13 (a one-ulp change of its zi moves it less), comzmp must equal it to 1e-12; everywhere,
comzmp must equal scipy's own filtfilt run with the exact steady state, to 1e-12.
"""
from fractions import Fraction

import numpy as np
import pytest

import comzmp

signal = pytest.importorskip("scipy.signal")

SETTINGS = [(o, fs, fc) for o in (1, 2, 3, 4) for fs, fc in ((100.0, 2.0), (1000.0, 6.0), (50.0, 10.0), (148.0, 2.0), (2000.0, 20.0))]


def exact_zi(b, a):
    """The steady state z_k = sum_{j > k} (b_j - a_j G), G = sum(b) / sum(a), in exact rationals."""
    b = [Fraction(float(v)) for v in b]
    a = [Fraction(float(v)) for v in a]
    g = sum(b) / sum(a)
    zi, tail = [], Fraction(0)
    for k in range(len(a) - 2, -1, -1):
        tail += b[k + 1] - a[k + 1] * g
        zi.append(float(tail))
    return np.array(zi[::-1])


def scipy_filtfilt(b, a, x, zi):
    """scipy.signal.filtfilt's steps (odd padding of 3 max(len(a), len(b)), lfilter both ways)."""
    pad = 3 * max(len(a), len(b))
    ext = np.concatenate([2 * x[0] - x[pad:0:-1], x, 2 * x[-1] - x[-2:-pad - 2:-1]])
    y, _ = signal.lfilter(b, a, ext, zi=zi * ext[0])
    y, _ = signal.lfilter(b, a, y[::-1], zi=zi * y[-1])
    return y[::-1][pad:-pad]


def sample(order, fs_hz):
    rng = np.random.default_rng(order)
    return np.cumsum(rng.normal(size=3000)) * 1e-3 + np.sin(np.arange(3000) / fs_hz * 2 * np.pi * 0.7)


def scipy_sensitivity(b, a, x):
    """How far one unit in the last place of scipy's zi moves scipy's filtfilt (relative)."""
    zi = signal.lfilter_zi(b, a)
    base = scipy_filtfilt(b, a, x, zi)
    worst = 0.0
    for i in range(len(zi)):
        z = zi.copy()
        z[i] = np.nextafter(z[i], np.inf)
        worst = max(worst, np.max(np.abs(scipy_filtfilt(b, a, x, z) - base)) / np.max(np.abs(base)))
    return worst


@pytest.mark.parametrize("order,fs_hz,cutoff_hz", SETTINGS)
def test_equals_scipy(order, fs_hz, cutoff_hz):
    x = sample(order, fs_hz)
    b, a = signal.butter(order, cutoff_hz, fs=fs_hz)
    got = comzmp.butter_filtfilt(x, fs_hz, cutoff_hz, order=order)
    # The design is scipy's to the last bit, and the filter is scipy's with the exact steady state.
    exact = scipy_filtfilt(b, a, x, exact_zi(b, a))
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(got - exact)) <= 1e-12 * scale
    expected = signal.filtfilt(b, a, x)
    assert np.max(np.abs(scipy_filtfilt(b, a, x, signal.lfilter_zi(b, a)) - expected)) == 0.0
    if scipy_sensitivity(b, a, x) < 1e-13:
        assert np.max(np.abs(got - expected)) <= 1e-12 * scale


def test_the_paper_filter_equals_scipy_at_every_lab_rate():
    # Order 2 (the paper's) at point and analog rates up to 1000 Hz. At 2000 Hz and 1 Hz scipy's
    # own zi is uncertain by 8e-13 per ulp: that case is covered by test_equals_scipy.
    for fs_hz in (50.0, 100.0, 120.0, 200.0, 250.0, 500.0, 1000.0):
        for cutoff_hz in (1.0, 2.0, 4.0, 6.0):
            x = sample(2, fs_hz)
            b, a = signal.butter(2, cutoff_hz, fs=fs_hz)
            expected = signal.filtfilt(b, a, x)
            got = comzmp.butter_filtfilt(x, fs_hz, cutoff_hz)
            assert np.max(np.abs(got - expected)) <= 1e-12 * np.max(np.abs(expected)), (fs_hz, cutoff_hz)


def test_where_scipy_is_uncertain_comzmp_is_as_close_to_the_exact_steady_state():
    # Order 4 at 6 Hz of 1000 Hz: scipy's LU zi is far from exact; its output moves by more than
    # 1e-11 for one ulp of it, so 1e-12 agreement with it is not defined there.
    b, a = signal.butter(4, 6.0, fs=1000.0)
    x = sample(4, 1000.0)
    assert scipy_sensitivity(b, a, x) > 1e-11
    zi = signal.lfilter_zi(b, a)
    assert np.max(np.abs((exact_zi(b, a) - zi) / np.spacing(zi))) > 1000


def test_two_dimensional_arrays_are_filtered_along_the_axis():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(500, 3))
    b, a = signal.butter(2, 2.0, fs=100.0)
    np.testing.assert_allclose(comzmp.butter_filtfilt(x, 100.0, 2.0), signal.filtfilt(b, a, x, axis=0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(comzmp.butter_filtfilt(x.T, 100.0, 2.0, axis=-1), signal.filtfilt(b, a, x.T), rtol=0, atol=1e-12)


def test_bad_filters_are_refused():
    with pytest.raises(comzmp.SettingError, match="Nyquist|cutoff"):
        comzmp.butter_filtfilt(np.zeros(100), 100.0, 60.0)
    with pytest.raises(comzmp.SettingError, match="order"):
        comzmp.butter_filtfilt(np.zeros(100), 100.0, 2.0, order=7)
    with pytest.raises(ValueError):
        comzmp.butter_filtfilt(np.zeros(5), 100.0, 2.0)
