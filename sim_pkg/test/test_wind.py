"""Wind: the 1 - cos gust exactly, the Dryden filters' spectra against MIL-F-8785C's PSD (a Welch
estimate of a long seeded run), the low-altitude intensities and scales by hand, determinism."""
import math

import numpy as np
import pytest

from sim_pkg.sim.wind import (FT, Gust, WindField, WindParams, dryden_psd,
                              mil_f_8785c_low_altitude)

DT = 0.05


def test_one_minus_cos_gust_shape_exactly():
    gust = Gust((2.0, -4.0, 1.0), start=3.0, duration=2.0)
    a = np.array([2.0, -4.0, 1.0])
    assert np.array_equal(gust.at(2.99), np.zeros(3))
    assert np.array_equal(gust.at(3.0), np.zeros(3))
    assert gust.at(3.5) == pytest.approx(0.5 * a, abs=1e-15)        # (1 - cos(pi / 2)) / 2
    assert gust.at(4.0) == pytest.approx(a, abs=1e-15)              # peak at mid-gust
    t = 3.3
    assert gust.at(t) == pytest.approx(a * 0.5 * (1.0 - math.cos(math.pi * 0.3)), abs=1e-15)
    assert gust.at(5.0) == pytest.approx(np.zeros(3), abs=1e-15)
    assert np.array_equal(gust.at(5.01), np.zeros(3))


def test_steady_plus_gusts_in_the_field():
    field = WindField(WindParams(steady=(1.0, 0.0, 0.0),
                                 gusts=(Gust((0.0, 2.0, 0.0), 1.0, 1.0),)), DT)
    winds = np.array([field.at_step(k) for k in range(60)])
    assert winds[0] == pytest.approx([1.0, 0.0, 0.0])
    assert winds[30] == pytest.approx([1.0, 2.0, 0.0])             # t = 1.5 s, mid-gust
    assert winds[25] == pytest.approx([1.0, 1.0, 0.0])             # t = 1.25 s
    with pytest.raises(ValueError, match='step'):
        field.at_step(5)


def test_mil_f_8785c_low_altitude_by_hand():
    """h = 100 ft, W20 = 30 kt: L_w = 100 ft, L_u = 100 / (0.177 + 0.0823)^1.2 ft, sigma_w =
    0.1 W20, sigma_u = sigma_w / (0.2593)^0.4."""
    w20 = 30 * 0.514444
    sigma, length = mil_f_8785c_low_altitude(100 * FT, w20)
    assert length[2] == pytest.approx(100 * FT)
    assert length[0] == length[1] == pytest.approx(100 / 0.2593 ** 1.2 * FT)
    assert sigma[2] == pytest.approx(0.1 * w20)
    assert sigma[0] == sigma[1] == pytest.approx(0.1 * w20 / 0.2593 ** 0.4)
    assert mil_f_8785c_low_altitude(0.5, w20) == mil_f_8785c_low_altitude(10 * FT, w20)


@pytest.mark.parametrize('axis', [0, 1, 2])
def test_dryden_psd_integrates_to_sigma_squared(axis):
    omega = np.linspace(0.0, 20000.0, 4_000_001)
    phi = dryden_psd(omega, 1.5, 10.0, 5.0, axis)
    assert np.trapezoid(phi, omega) == pytest.approx(1.5 ** 2, rel=2e-3)   # tail beyond 2e4


def welch(y, nperseg):
    """One-sided PSD [unit^2 / Hz] by Welch's method: Hann windows, half overlap."""
    win = np.hanning(nperseg)
    step = nperseg // 2
    segments = [y[i:i + nperseg] for i in range(0, len(y) - nperseg + 1, step)]
    spectra = [np.abs(np.fft.rfft(win * (s - s.mean()))) ** 2 for s in segments]
    psd = np.mean(spectra, axis=0) / (np.sum(win ** 2) / DT)
    psd[1:-1] *= 2.0
    return np.fft.rfftfreq(nperseg, DT), psd


def test_dryden_spectrum_matches_the_definition():
    """2^17 steps (109 min) of seeded turbulence (u along a steady east wind, v north, w up):
    in 0.04 .. 2 Hz the Welch estimate (102 s Hann segments), averaged over 6 log-spaced bands,
    is the definition's 2 pi Phi(2 pi f) within 12 % (the estimate scatters by about 5 % in the
    lowest band, less above; the sampled process aliases < 2 % below 2 Hz), and the variance is
    sigma^2 within 8 %."""
    sigma, length, airspeed = (2.0, 1.5, 1.0), (10.0, 6.0, 2.0), 5.0
    field = WindField(WindParams(steady=(3.0, 0.0, 0.0), sigma=sigma, length=length,
                                 airspeed=airspeed), DT, seed=7)
    wind = np.array([field.at_step(k) for k in range(2 ** 17)]) - [3.0, 0.0, 0.0]
    edges = np.geomspace(0.04, 2.0, 7)
    for axis in range(3):
        f, psd = welch(wind[:, axis], 2048)
        theory = 2.0 * math.pi * dryden_psd(2.0 * math.pi * f, sigma[axis], length[axis],
                                            airspeed, axis)
        for lo, hi in zip(edges[:-1], edges[1:]):
            band = (f >= lo) & (f < hi)
            assert psd[band].mean() == pytest.approx(theory[band].mean(), rel=0.12), (
                axis, lo, hi)
        assert wind[:, axis].var() == pytest.approx(sigma[axis] ** 2, rel=0.08)


def test_turbulence_is_a_function_of_the_seed_and_the_step():
    params = WindParams(sigma=(1.0, 1.0, 0.5), length=(20.0, 20.0, 5.0), airspeed=5.0)

    def run(seed, vehicle=0):
        field = WindField(params, DT, seed, vehicle)
        return np.array([field.at_step(k) for k in range(100)])
    assert np.array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))
    assert not np.array_equal(run(1), run(1, vehicle=1))


def test_bad_wind_parameters_are_refused():
    with pytest.raises(ValueError, match='sigma'):
        WindParams(sigma=(-1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='duration'):
        Gust((1.0, 0.0, 0.0), 1.0, 0.0)
    with pytest.raises(ValueError, match='finite'):
        WindParams(steady=(float('nan'), 0.0, 0.0))
