"""Wind of aersom_twin.aero.wind: mean and shear, seeded Dryden / Gauss-Markov turbulence, gusts, Taylor shift."""

import math

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.signal import welch

from aersom_twin.aero import CALM, GustConfig, TurbulenceConfig, WindConfig, WindField, mil_f_8785c_wind, wind_at
from aersom_twin.aero.wind_config import mil_f_8785c_low_altitude

DT = 0.01
P0 = np.array([0.0, 0.0, 10.0])
SIGMA = np.array([1.0, 0.8, 0.5])
DRYDEN = WindConfig(turbulence=TurbulenceConfig(model="dryden", intensity_m_s=tuple(SIGMA), length_scale_m=(5, 4, 3),
                                                advection_speed_m_s=10.0))
T_DRYDEN = np.array([5.0, 4.0, 3.0]) / 10.0  # T = L / V
T_GM = np.array([0.5, 0.3, 0.8])
GAUSS_MARKOV = WindConfig(turbulence=TurbulenceConfig(model="gauss_markov", intensity_m_s=tuple(SIGMA),
                                                      time_constant_s=tuple(T_GM)))


def _first_order(f, var, T):
    return 4 * var * T / (1 + (2 * np.pi * f * T) ** 2)


def _dryden_lateral(f, var, T):
    x = (2 * np.pi * f * T) ** 2
    return 2 * var * T * (1 + 3 * x) / (1 + x) ** 2


def _fit_corner(series, model, T_guess):
    """Least-squares fit of (variance, T) of ``model`` to the Welch PSD in log space, below 10 corners."""
    f, S = welch(series, fs=1 / DT, nperseg=8192)
    keep = (f > 0) & (f < 10 / (2 * np.pi * T_guess))
    f, S = f[keep], S[keep]

    def res(x):
        return np.log(model(f, math.exp(x[0]), math.exp(x[1]))) - np.log(S)

    x = least_squares(res, [math.log(np.var(series)), math.log(T_guess * 2)]).x
    return 1 / (2 * np.pi * math.exp(x[1]))


@pytest.mark.parametrize("config,T,models", [
    (DRYDEN, T_DRYDEN, (_first_order, _dryden_lateral, _dryden_lateral)),
    (GAUSS_MARKOV, T_GM, (_first_order, _first_order, _first_order)),
])
def test_ten_minutes_of_turbulence_have_the_specified_variance_and_corner(config, T, models):
    w = WindField(config, np.random.default_rng(7)).series(P0, 600.0, DT)
    assert np.allclose(w.mean(axis=0), 0.0, atol=0.1)
    for k in range(3):
        assert np.var(w[:, k]) == pytest.approx(SIGMA[k] ** 2, rel=0.10)
        assert _fit_corner(w[:, k], models[k], T[k]) == pytest.approx(1 / (2 * np.pi * T[k]), rel=0.20)
    assert abs(np.corrcoef(w[:, 0], w[:, 1])[0, 1]) < 0.1  # independent axes


def test_a_wrong_spectrum_shape_fits_a_wrong_corner():
    """The corner check can fail: the first-order shape fitted to Dryden's lateral spectrum misses."""
    w = WindField(DRYDEN, np.random.default_rng(7)).series(P0, 600.0, DT)
    corner = _fit_corner(w[:, 1], _first_order, T_DRYDEN[1])
    assert corner != pytest.approx(1 / (2 * np.pi * T_DRYDEN[1]), rel=0.20)


def test_the_same_seed_gives_the_same_series_however_it_is_read():
    a = WindField(DRYDEN, np.random.default_rng(11)).series(P0, 20.0, DT)
    b = WindField(DRYDEN, np.random.default_rng(11)).series(P0, 20.0, DT)
    assert np.array_equal(a, b)
    c = WindField(DRYDEN, np.random.default_rng(12)).series(P0, 20.0, DT)
    assert not np.allclose(a, c)
    # stepping at the 1 kHz physics rate reads the same field at the same times
    f = WindField(DRYDEN, np.random.default_rng(11))
    fine = []
    for k in range(2000):
        if k % 10 == 0:
            fine.append(f.at(P0))
        f.step(0.001)
    assert np.allclose(np.array(fine), a[:200], atol=1e-12)


def test_calm_air_is_calm_and_mean_wind_follows_the_power_law():
    f = WindField(CALM, np.random.default_rng(0))
    assert np.all(f.at_points(np.array([[0, 0, 1.0], [5, 3, 20.0]])) == 0.0)
    cfg = WindConfig(mean_m_s=(6.0, 0.0, 0.0), shear_exponent=1 / 7, reference_height_m=10.0)
    f = WindField(cfg, np.random.default_rng(0))
    assert np.allclose(f.at([0, 0, 10.0]), [6.0, 0, 0])
    assert f.at([0, 0, 2.0])[0] == pytest.approx(6.0 * 0.2 ** (1 / 7))
    assert np.all(f.at([0, 0, -1.0]) == 0.0)  # below ground
    uniform = WindField(WindConfig(mean_m_s=(1.0, 2.0, 0.0)), np.random.default_rng(0))
    assert np.allclose(uniform.at([3, 3, 0.5]), [1.0, 2.0, 0.0])


def test_one_minus_cosine_gust():
    g = GustConfig(at_s=1.0, peak_m_s=(0.0, 4.0, -1.0), duration_s=2.0)
    f = WindField(WindConfig(gusts=(g,)), np.random.default_rng(0))
    w = f.series(P0, 4.0, DT)
    t = np.arange(w.shape[0]) * DT
    expect = np.where((t >= 1.0) & (t <= 3.0), 0.5 * (1 - np.cos(np.pi * (t - 1.0))), 0.0)
    assert np.allclose(w[:, 1], 4.0 * expect, atol=1e-9) and np.allclose(w[:, 2], -expect, atol=1e-9)
    assert np.max(w[:, 1]) == pytest.approx(4.0, abs=1e-3)


def test_taylor_frozen_turbulence_shifts_points_along_the_wind():
    cfg = WindConfig(mean_m_s=(5.0, 0.0, 0.0), turbulence=DRYDEN.turbulence,
                     gusts=(GustConfig(at_s=3.0, peak_m_s=(2.0, 0.0, 0.0), duration_s=1.0),))
    f = WindField(cfg, np.random.default_rng(5), lookahead_s=0.5)
    up, down = np.array([0.0, 0.0, 10.0]), np.array([2.0, 0.0, 10.0])  # 2 m downwind (V = 10 m/s): 0.2 s later
    a, b = [], []
    for _ in range(800):
        a.append(f.at(up))
        b.append(f.at(down))
        f.step(DT)
    a, b = np.array(a), np.array(b)
    assert np.allclose(b[20:], a[:-20], atol=1e-9)
    assert not np.allclose(a, b)
    side = f.at_points(np.array([[0.0, 3.0, 10.0], [0.0, 0.0, 10.0]]))  # across the wind: same turbulence
    assert np.allclose(side[0], side[1])


def test_compiled_wind_at_reads_the_same_arrays():
    f = WindField(DRYDEN, np.random.default_rng(2), lookahead_s=0.2)
    f.prepare(0.2)
    out = np.empty(3)
    wp, table, gusts = f.kernel_arrays()
    wind_at(0.15, P0, wp, table, gusts, out)
    for _ in range(15):
        f.step(DT)
    assert np.allclose(f.at(P0), out)
    with pytest.raises(ValueError, match="lookahead"):
        f.prepare(f.t_s + 1.0)


def test_mil_f_8785c_low_altitude_model():
    sigma, L = mil_f_8785c_low_altitude(1000 * 0.3048, 10.0)
    assert np.allclose(sigma, 1.0) and np.allclose(L, 1000 * 0.3048)  # isotropic at 1000 ft
    sigma, L = mil_f_8785c_low_altitude(10 * 0.3048, 10.0)
    d = 0.177 + 0.000823 * 10
    assert sigma[2] == pytest.approx(1.0) and sigma[0] == pytest.approx(1.0 / d**0.4)
    assert L[2] == pytest.approx(3.048) and L[0] == pytest.approx(10 / d**1.2 * 0.3048)
    assert mil_f_8785c_low_altitude(0.5, 10.0) == mil_f_8785c_low_altitude(3.048, 10.0)  # 10 ft floor
    light, moderate = mil_f_8785c_wind("light", altitude_m=10.0), mil_f_8785c_wind("moderate", altitude_m=10.0)
    assert light.mean_m_s[0] == pytest.approx(15 * 0.514444, rel=1e-4)  # W20 = 15 kt
    assert moderate.turbulence.intensity_m_s[2] == pytest.approx(2 * light.turbulence.intensity_m_s[2])
    assert light.turbulence.intensity_m_s[2] == pytest.approx(0.1 * 15 * 0.514444, rel=1e-4)
    w = WindField(light, np.random.default_rng(0)).series([0.0, 0.0, 10.0], 2.0, DT)
    assert np.all(np.isfinite(w)) and w[:, 0].mean() > 7.0


def test_configs_refuse_bad_values():
    with pytest.raises(ValueError, match="model"):
        TurbulenceConfig(model="karman")
    with pytest.raises(ValueError, match="length_scale_m"):
        TurbulenceConfig(model="dryden", intensity_m_s=(1, 1, 1))
    with pytest.raises(ValueError, match="mean wind"):
        WindConfig(turbulence=TurbulenceConfig(model="dryden", intensity_m_s=(1, 1, 1), length_scale_m=(5, 5, 5)))
    with pytest.raises(ValueError):
        GustConfig(at_s=0.0, peak_m_s=(1.0, 0.0), duration_s=1.0)
