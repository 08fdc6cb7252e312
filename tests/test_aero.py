"""Aerodynamic force laws of aersom_twin.aero and the per-step aero_step (physics checks)."""

import math

import numpy as np
import pytest

from aersom_twin.aero import (
    aero_coefficients,
    aero_step,
    blade_pass_factor,
    body_drag_B,
    ceiling_effect_ratio,
    cylinder_drag_I,
    ground_effect_ratio,
    hover_induced_velocity_m_s,
    imbalance_force,
    inflow_thrust_factor,
    rolling_moment,
    rotor_drag_force,
    rotor_frames_I,
    rotor_phase_step,
)
from aersom_twin.aero.coefficients import (
    C_CDA_X,
    C_CE_CAP,
    C_CE_K1,
    C_CE_K2,
    C_CT0,
    C_GE_CAP,
    C_KH,
    C_KROLL,
    C_RADIUS,
    C_RHO,
    C_S2,
    C_THETA75,
    C_UNBALANCE,
)
from aersom_twin.aero.vibration import disc_reference_axes
from aersom_twin.params import GRAVITY_M_S2, PAPER_ROBOT
from aersom_twin.vehicle import rotor_geometry

VEHICLE, AERO, VIBRATION = PAPER_ROBOT.vehicle, PAPER_ROBOT.aero, PAPER_ROBOT.vibration  # the paper's robot's sections

COEF = aero_coefficients()
R = AERO.rotor_radius_m
RHO = AERO.air_density_kg_m3
GEOM = rotor_geometry()
# hover: six tilted rotors carry the weight
OMEGA_H = math.sqrt(VEHICLE.weight_n / (6 * VEHICLE.thrust_coeff_N_s2 * math.cos(VEHICLE.tilt_rad)))
T_H = VEHICLE.thrust_coeff_N_s2 * OMEGA_H**2


def _inflow(v_inplane, v_axial, omega=OMEGA_H):
    return inflow_thrust_factor(v_inplane, v_axial, omega, R, COEF[C_CT0], COEF[C_S2], COEF[C_THETA75])


def _step(coef=COEF, *, v_IB=(0, 0, 0), w_B=(0, 0, 0), wind=(0, 0, 0), omega=None, R_IB=None, p_IB=(0, 0, 1.5),
          d_below=None, d_above=None, phi=None):
    R_IB = np.eye(3) if R_IB is None else R_IB
    p_IB = np.asarray(p_IB, float)
    p_IR, z_IR = np.empty((6, 3)), np.empty((6, 3))
    rotor_frames_I(p_IB, R_IB, GEOM.p_BR, GEOM.z_B, p_IR, z_IR)
    omega = np.full(6, OMEGA_H) if omega is None else np.asarray(omega, float)
    wind_I = np.asarray(wind, float)
    out = dict(f=np.empty(6), vi=np.zeros(6), e=np.empty((6, 3)), w=np.empty(6))  # vi: no last step
    aero_step(coef, p_IR, z_IR, omega, GEOM.spin.astype(float), np.zeros(6) if phi is None else phi, p_IB,
              np.asarray(v_IB, float), np.asarray(w_B, float), R_IB, np.tile(wind_I, (6, 1)), wind_I,
              np.full(6, np.inf) if d_below is None else np.asarray(d_below, float),
              np.full(6, np.inf) if d_above is None else np.asarray(d_above, float),
              out["f"], out["vi"], out["e"], out["w"])
    return out, p_IR, z_IR


def test_the_inflow_solve_started_from_a_guess_finds_the_same_root():
    """aero_step starts each rotor's solve from the last step's induced velocity: from any start the
    root is the cold start's (to the solve's 1e-14 in inflow ratio), over flight states and bad guesses."""
    rng = np.random.default_rng(0)
    for _ in range(3000):
        V, ax, om = rng.uniform(0, 12), rng.uniform(-4, 4), rng.uniform(200, 900)
        f0, v0 = _inflow(V, ax, om)
        for guess in (v0 * rng.uniform(0.5, 1.5), rng.uniform(0, 40), 1e-300, -3.0, math.nan):
            f1, v1 = inflow_thrust_factor(V, ax, om, R, COEF[C_CT0], COEF[C_S2], COEF[C_THETA75], guess)
            assert abs(f1 - f0) < 1e-12 and abs(v1 - v0) < 1e-11 * om * R


def test_hover_speed_is_the_expected_one():
    assert OMEGA_H == pytest.approx(430.0, rel=0.01)


def test_zero_airspeed_gives_zero_drag():
    out = np.empty(3)
    body_drag_B(RHO, 0.13, 0.13, 0.33, np.zeros(3), out)
    assert np.all(out == 0.0)
    rotor_drag_force(COEF[C_KH], OMEGA_H, np.zeros(3), out)
    assert np.all(out == 0.0)
    # the vehicle moving with the wind: no airspeed anywhere, no aerodynamic wrench (unbalance off)
    res, _, _ = _step(aero_coefficients(imbalance=False), v_IB=(3.0, -1.0, 0.5), wind=(3.0, -1.0, 0.5))
    assert np.allclose(res["w"], 0.0, atol=1e-12)
    assert np.allclose(res["f"], [blade_pass_factor(VIBRATION.blade_pass_ripple_fraction, 2, 0.0)] * 6)


def test_rotor_drag_is_proportional_to_speed_and_inplane_airspeed_and_opposes_it():
    k_h = COEF[C_KH]
    assert k_h == pytest.approx(2.1364 * VEHICLE.thrust_coeff_N_s2 / R, rel=1e-3)  # RotorPy scaled, ~9.0e-4
    v = np.array([2.0, -1.0, 0.0])
    F1, F2, F3 = np.empty(3), np.empty(3), np.empty(3)
    rotor_drag_force(k_h, 400.0, v, F1)
    rotor_drag_force(k_h, 800.0, v, F2)
    rotor_drag_force(k_h, 400.0, 3.0 * v, F3)
    assert np.allclose(F2, 2.0 * F1) and np.allclose(F3, 3.0 * F1)
    assert F1 @ v < 0 and np.linalg.norm(np.cross(F1, v)) < 1e-12
    assert np.linalg.norm(F1) == pytest.approx(k_h * 400.0 * np.linalg.norm(v))
    # in aero_step only the in-plane airspeed loads the rotor: a single rotor, axial wind only
    res, _, _ = _step(aero_coefficients(body_drag=False, imbalance=False, rolling_moment=False),
                      wind=-4.0 * GEOM.z_B[0], omega=[OMEGA_H, 0, 0, 0, 0, 0])
    assert np.allclose(res["w"][:3], 0.0, atol=1e-12)


def test_rolling_moment_lies_along_the_inplane_velocity_and_flips_with_spin():
    v = np.array([3.0, 0.0, 0.0])
    Mp, Mm = np.empty(3), np.empty(3)
    rolling_moment(COEF[C_KROLL], 430.0, 1.0, v, Mp)
    rolling_moment(COEF[C_KROLL], 430.0, -1.0, v, Mm)
    assert np.allclose(Mp, -Mm) and np.allclose(Mp, COEF[C_KROLL] * 430.0 * v)
    # spin = -1: the rotor turns about +z (counter-clockwise seen from above); moving along +x the advancing
    # blade is on -y, it lifts more and rolls the disc about -x
    assert Mm[0] < 0
    assert COEF[C_KROLL] == pytest.approx(1e-6 * (R / 0.127) ** 4, rel=1e-9)


def test_ground_effect_is_cheeseman_bennett_at_one_and_two_radii():
    cap = COEF[C_GE_CAP]
    for zr in (1.0, 2.0):
        assert ground_effect_ratio(zr * R, R, cap, 0.0, 6.9) == pytest.approx(1.0 / (1.0 - (1.0 / (4 * zr)) ** 2))
    assert ground_effect_ratio(math.inf, R, cap, 0.0, 6.9) == 1.0
    assert ground_effect_ratio(0.01, R, cap, 0.0, 6.9) == pytest.approx(4.0 / 3.0)  # capped at z = R/2
    assert ground_effect_ratio(R, R, cap, 6.9, 6.9) == pytest.approx(1.0 / (1.0 - 1.0 / 32.0))  # V = v_i halves it
    # through aero_step: the factor of a rotor 1 R above the ground, others free
    d = np.full(6, np.inf)
    d[2] = R
    res, _, _ = _step(aero_coefficients(blade_pass=False), d_below=d)
    assert res["f"][2] == pytest.approx(1.0 / (1.0 - 1.0 / 16.0), rel=1e-9)
    assert np.allclose(np.delete(res["f"], 2), 1.0)


def test_ceiling_effect_follows_its_model_and_is_capped():
    k1, k2, cap = COEF[C_CE_K1], COEF[C_CE_K2], COEF[C_CE_CAP]
    ds = np.array([0.5, 1.0, 2.0, 4.0]) * R
    ratios = [ceiling_effect_ratio(d, R, k1, k2, cap) for d in ds]
    for d, r in zip(ds, ratios):
        assert r == pytest.approx(1.0 / (1.0 - (R / (d + k2 * R)) ** 2 / k1))
    assert all(a > b > 1.0 for a, b in zip(ratios, ratios[1:]))
    assert ceiling_effect_ratio(0.0, R, k1, k2, cap) == ratios[0]
    assert ceiling_effect_ratio(math.inf, R, k1, k2, cap) == 1.0


def test_translational_lift_raises_thrust_with_inplane_speed_and_tends_to_hover():
    f0, vi0 = _inflow(0.0, 0.0)
    assert f0 == pytest.approx(1.0, abs=1e-12)
    assert vi0 == pytest.approx(hover_induced_velocity_m_s(T_H), rel=1e-9)
    speeds = [1e-3, 0.5, 1.0, 2.0, 5.0, 10.0]
    f = [_inflow(v, 0.0)[0] for v in speeds]
    assert f[0] == pytest.approx(1.0, abs=1e-6)
    assert all(b > a for a, b in zip(f, f[1:]))
    assert 1.02 < f[speeds.index(5.0)] < 1.2  # a few to ~10 % at 5 m/s: translational lift
    assert _inflow(5.0, 0.0)[1] < vi0  # the in-plane flow carries the wake away: less induced velocity


def test_axial_inflow_slope_agrees_with_rotorpy_scaled_k_z():
    """Climbing into the air lowers the thrust; the blade element slope should land near RotorPy's
    induced-inflow coefficient scaled like k_h (k_z / k_eta * R_hb = 4.17 -> 4.17 c_F / R)."""
    dv = 0.05
    slope = (_inflow(0.0, dv)[0] - _inflow(0.0, -dv)[0]) * T_H / (2 * dv)  # dT/dV_axial, N/(m/s)
    k_z = 2.32e-4 / 5.57e-6 * 0.10 * VEHICLE.thrust_coeff_N_s2 / R
    assert slope < 0
    assert -slope / OMEGA_H == pytest.approx(k_z, rel=0.2)


def test_inflow_model_limits():
    assert _inflow(0.0, 100.0)[0] == 0.0  # climbing faster than the blades: windmill, no thrust
    assert _inflow(0.0, -50.0)[0] == pytest.approx(_inflow(0.0, -7.0)[0])  # vortex ring: clamped at -v_h
    assert _inflow(3.0, 1.0, omega=0.0) == (1.0, 0.0)


def test_body_drag_of_5_m_s_wind_on_a_hovering_vehicle():
    res, _, _ = _step(aero_coefficients(rotor_drag=False, imbalance=False), wind=(5.0, 0.0, 0.0))
    cda_x = AERO.body_drag_coeff * AERO.body_area_B_m2[0]
    assert COEF[C_CDA_X] == cda_x
    F = res["w"][:3]
    assert np.allclose(F, [0.5 * RHO * cda_x * 25.0, 0.0, 0.0], rtol=1e-12, atol=1e-12)
    assert np.allclose(res["w"][3:], 0.0, atol=1e-12)  # centre of pressure at the centre of mass
    # with rotor drag: each rotor adds k_h omega times the in-plane part of the 5 m/s; for the alternating
    # +-30 deg tilts sum_j (1 - z_jx^2) = 6 - 3 sin^2(alpha) = 5.25 and the cross terms cancel
    res, _, z = _step(aero_coefficients(imbalance=False), wind=(5.0, 0.0, 0.0))
    predicted = 0.5 * RHO * cda_x * 25.0 + COEF[C_KH] * OMEGA_H * 5.0 * (6.0 - 3.0 * math.sin(VEHICLE.tilt_rad) ** 2)
    assert np.sum(1.0 - z[:, 0] ** 2) == pytest.approx(5.25)
    assert res["w"][0] == pytest.approx(predicted, rel=1e-9)
    assert np.allclose(res["w"][1:3], 0.0, atol=1e-9)
    assert 10.0 < predicted < 14.0  # ~2.0 N airframe + ~10.2 N rotor drag: 14 % of the weight
    assert predicted / VEHICLE.weight_n < 0.2


def test_aero_wrench_rotates_with_the_frame():
    rng = np.random.default_rng(3)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    Rr = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                   [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                   [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    v, wind, wB = np.array([1.0, 2.0, -0.5]), np.array([-3.0, 0.5, 1.0]), np.array([0.3, -0.2, 0.5])
    phi = rng.uniform(0, 2 * np.pi, 6)
    a, _, _ = _step(v_IB=v, wind=wind, w_B=wB, phi=phi)
    b, _, _ = _step(v_IB=Rr @ v, wind=Rr @ wind, w_B=wB, R_IB=Rr, phi=phi)
    assert np.allclose(b["w"][:3], Rr @ a["w"][:3]) and np.allclose(b["w"][3:], Rr @ a["w"][3:])
    assert np.allclose(b["f"], a["f"]) and np.allclose(b["vi"], a["vi"])


def test_hub_drag_damps_yaw_rate():
    res, _, _ = _step(aero_coefficients(imbalance=False, body_drag=False), w_B=(0.0, 0.0, 1.0))
    assert res["w"][5] < 0


def test_imbalance_force_is_once_per_revolution_with_the_stated_amplitude():
    U = COEF[C_UNBALANCE]
    G, m, wmax = VIBRATION.balance_grade_mm_s * 1e-3, VIBRATION.prop_mass_kg, VEHICLE.rotor_speed_max_rad_s
    assert U == pytest.approx(m * G / wmax)  # ISO 21940-11: e = G / omega_max
    z = GEOM.z_B[1]
    xr, yr = np.empty(3), np.empty(3)
    disc_reference_axes(z, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), xr, yr)
    assert abs(xr @ z) < 1e-12 and abs(yr @ z) < 1e-12 and xr @ yr == pytest.approx(0.0, abs=1e-12)
    dt, n = 1e-4, 20000  # 2 s at 10 kHz
    phi, om, spin = np.zeros(1), np.array([OMEGA_H]), np.array([-1.0])
    Fx = np.empty(n)
    F = np.empty(3)
    for k in range(n):
        imbalance_force(U, OMEGA_H, phi[0], xr, yr, F)
        assert F @ z == pytest.approx(0.0, abs=1e-15)
        Fx[k] = F @ xr
        rotor_phase_step(phi, om, spin, dt)
    spec = np.abs(np.fft.rfft(Fx * np.hanning(n)))
    f = np.fft.rfftfreq(n, dt)
    assert f[np.argmax(spec)] == pytest.approx(OMEGA_H / (2 * np.pi), abs=1.0 / (n * dt))  # once per revolution
    # a pure sinusoid at the rotor frequency: least squares leaves nothing else, amplitude U omega^2
    t = np.arange(n) * dt
    basis = np.column_stack([np.cos(OMEGA_H * t), np.sin(OMEGA_H * t)])
    coef, *_ = np.linalg.lstsq(basis, Fx, rcond=None)
    assert np.hypot(*coef) == pytest.approx(U * OMEGA_H**2, rel=1e-6)  # ~0.08 N at hover
    assert np.max(np.abs(Fx - basis @ coef)) < 1e-9 * U * OMEGA_H**2


def test_blade_pass_ripple_is_at_twice_the_rotor_angle():
    a = VIBRATION.blade_pass_ripple_fraction
    assert blade_pass_factor(a, 2, 0.0) == pytest.approx(1 + a)
    assert blade_pass_factor(a, 2, np.pi / 2) == pytest.approx(1 - a)
    assert blade_pass_factor(a, 2, np.pi) == pytest.approx(1 + a)
    # any blade count: 1 + a cos(N phi) (computed from cos phi by Chebyshev's recurrence)
    for blades in range(6):
        for phi in np.random.default_rng(blades).uniform(0.0, 2 * np.pi, 500):
            assert abs(blade_pass_factor(1.0, float(blades), phi) - (1.0 + math.cos(blades * phi))) < 1e-14


def test_disc_axes_given_in_the_body_frame_give_the_same_wrench():
    """aero_step rotates each disc's unbalance axes from B when the plant gives them (fixed on the airframe)
    instead of projecting B's axes on the disc every step: the same wrench, over random attitudes and phases."""
    rng = np.random.default_rng(4)
    axes_B = np.zeros((2, 6, 3))
    for j in range(6):
        disc_reference_axes(GEOM.z_B[j], np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), axes_B[0, j], axes_B[1, j])
    for _ in range(50):
        q = rng.standard_normal(4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        R_IB = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        p_IB, v_IB = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
        w_B, wind = rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3)
        p_IR, z_IR = np.empty((6, 3)), np.empty((6, 3))
        rotor_frames_I(p_IB, R_IB, GEOM.p_BR, GEOM.z_B, p_IR, z_IR)
        omega, phi = rng.uniform(300, 700, 6), rng.uniform(0, 2 * np.pi, 6)
        wrenches = []
        for given in (None, axes_B):
            out = [np.empty(6), np.zeros(6), np.empty((6, 3)), np.empty(6)]
            aero_step(COEF, p_IR, z_IR, omega, GEOM.spin.astype(float), phi, p_IB, v_IB, w_B, R_IB,
                      np.tile(wind, (6, 1)), wind, np.full(6, np.inf), np.full(6, np.inf), *out, np.empty((8, 3)),
                      given)
            wrenches.append(out[3])
        assert COEF[C_UNBALANCE] > 0 and np.allclose(wrenches[0], wrenches[1], rtol=0, atol=1e-13)


def test_the_inflow_solve_lands_on_the_root_of_the_momentum_balance():
    """The safeguarded Newton solve (which stops one step after its residual falls below 1e-8, the step
    then landing within rounding of the root) against bisection to the last bit of the same balance."""
    ct0, s2, th = COEF[C_CT0], COEF[C_S2], COEF[C_THETA75]

    def bisected(V, v_ax, om):
        omega_R = om * R
        mu, lam_c = V / omega_R, max(v_ax / omega_R, -math.sqrt(ct0 / 2.0))
        k = th / 3.0 * (1.0 + 1.5 * mu * mu)
        lo, hi = 0.0, 2.0 * k
        if lam_c >= hi:
            return 0.0, 0.0
        for _ in range(200):
            lam = 0.5 * (lo + hi)
            if lam - lam_c - s2 * (k - 0.5 * lam) / (2.0 * math.sqrt(mu * mu + lam * lam)) > 0.0:
                hi = lam
            else:
                lo = lam
        lam = 0.5 * (lo + hi)
        return max(s2 * (k - 0.5 * lam), 0.0) / ct0, (lam - lam_c) * omega_R

    rng = np.random.default_rng(1)
    for _ in range(3000):
        V, v_ax, om = rng.uniform(0, 12), rng.uniform(-4, 4), rng.uniform(200, 900)
        f0, v0 = bisected(V, v_ax, om)
        for guess in (0.0, v0 * rng.uniform(0.9, 1.1), v0 * (1 + 1e-4 * rng.standard_normal())):
            f1, v1 = inflow_thrust_factor(V, v_ax, om, R, ct0, s2, th, guess)
            assert abs(f1 - f0) < 2e-13 and abs(v1 - v0) < 2e-14 * om * R


def test_cylinder_drag_uses_only_the_cross_flow():
    out = np.empty(3)
    axis = np.array([0.0, 0.0, 1.0])
    cylinder_drag_I(RHO, 1.2, 0.068, 0.165, np.array([0.0, 0.0, 5.0]), axis, out)
    assert np.all(out == 0.0)
    cylinder_drag_I(RHO, 1.2, 0.068, 0.165, np.array([4.0, 0.0, 3.0]), axis, out)
    assert np.allclose(out, [-0.5 * RHO * 1.2 * 0.068 * 0.165 * 16.0, 0.0, 0.0])


def test_coefficient_switches_and_params_are_in_the_bundle():
    assert AERO == AERO and VIBRATION == VIBRATION
    off = aero_coefficients(rotor_drag=False, rolling_moment=False, body_drag=False, imbalance=False)
    assert off[C_KH] == off[C_KROLL] == off[C_CDA_X] == off[C_UNBALANCE] == 0.0
    assert COEF[C_RHO] == 1.225 and COEF[C_RADIUS] == pytest.approx(0.2159)
    assert GRAVITY_M_S2 * VEHICLE.total_mass_kg == pytest.approx(6 * T_H * math.cos(VEHICLE.tilt_rad))
