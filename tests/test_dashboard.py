"""Dashboard pieces that need no browser: battery model, history buffer, real-time loop."""

from __future__ import annotations

import numpy as np
import pytest

from aersom_twin.dashboard.battery import BatteryModel, hover_rotor_power_w
from aersom_twin.dashboard.config import ServeConfig
from aersom_twin.dashboard.runtime import History
from aersom_twin.params import BATTERY, VEHICLE
from aersom_twin.vehicle import Allocation


def _hover_speeds() -> np.ndarray:
    return Allocation(VEHICLE).solve(np.array([0.0, 0.0, VEHICLE.weight_n, 0, 0, 0])).omega_rad_s


def test_hover_power_is_positive_and_physical():
    p = hover_rotor_power_w()
    # 8.9 kg on six 17 in props: a few hundred watts of shaft power (ideal induced power ~ 0.5 kW).
    assert 200.0 < p < 2000.0


def test_battery_at_hover_reproduces_paper_discharge():
    """At the paper's operating point the pack falls 25.0 -> 22.5 V in 8.4 min."""
    b = BatteryModel()
    w = _hover_speeds()
    t = 0.0
    b.update(t, w)
    half = None
    while t < BATTERY.endurance_s - 1e-9:
        t += 0.5
        b.update(t, w)
        if half is None and t >= BATTERY.endurance_s / 2:
            half = b.reading()
    end = b.reading()
    assert half.voltage_v == pytest.approx((BATTERY.voltage_full_v + BATTERY.voltage_end_v) / 2, abs=0.01)
    assert half.endurance_s == pytest.approx(BATTERY.endurance_s / 2, rel=0.02)
    assert end.voltage_v == pytest.approx(BATTERY.voltage_end_v, abs=0.01)
    assert end.endurance_s == pytest.approx(0.0, abs=2.0)


def test_battery_drains_faster_at_higher_power_and_not_when_idle():
    hard, idle = BatteryModel(), BatteryModel()
    w = 1.2 * _hover_speeds()  # 1.2^3 = 1.728 x hover power
    for k in range(0, 601):
        hard.update(k * 0.1, w)
        idle.update(k * 0.1, np.zeros(6))
    used = 1.0 - hard.reading().charge_fraction
    assert used == pytest.approx(60.0 * 1.728 / BATTERY.endurance_s, rel=1e-6)
    assert idle.reading().charge_fraction == 1.0
    # Endurance left at the recent (hard) power is shorter than at hover by the power ratio.
    r = hard.reading()
    assert r.endurance_s == pytest.approx(r.charge_fraction * BATTERY.endurance_s / 1.728, rel=0.05)


def test_history_is_chronological_after_wrapping():
    h = History(["a", "b"], length=5)
    for k in range(12):
        h.append(float(k), {"a": 10.0 * k} if k % 2 else {"a": 10.0 * k, "b": -k})
    arr = h.arrays()
    assert list(arr["t"]) == [7.0, 8.0, 9.0, 10.0, 11.0]
    assert list(arr["a"]) == [70.0, 80.0, 90.0, 100.0, 110.0]
    assert np.isnan(arr["b"][0]) and arr["b"][1] == -8.0


def test_serve_config_defaults_to_loopback_and_rejects_bad_port():
    assert ServeConfig().host == "127.0.0.1"
    with pytest.raises(ValueError, match="port"):
        ServeConfig(port=70000)
