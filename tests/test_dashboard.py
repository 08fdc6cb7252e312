"""Dashboard pieces that need no browser or server: battery model, history buffer, config, contact-mission YAML."""

from __future__ import annotations

from pathlib import Path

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


def test_contact_mission_yaml_validates_with_blade_task_and_planned_angles(tmp_path):
    from aersom_twin.dashboard import _perception as P
    from aersom_twin.dashboard.panels.contacts import contact_mission_yaml
    from aersom_twin.mission import load_mission_text

    CT = P.get("ContactTarget")
    targets = [CT(p_I=np.array([0.98, 0.01, 1.20]), n_I=np.array([-1.0, 0.0, 0.0]), uv=np.array([0.5, 0.5])),
               CT(p_I=np.array([1.01, -0.40, 1.32]), n_I=np.array([-0.9057, 0.0044, 0.424]), uv=np.array([0.2, 0.7]))]
    stl = Path(__file__).resolve().parents[1] / "web_assets" / "blade.stl"
    text = contact_mission_yaml("picked", targets, start_m=(0.0, 0.0, 1.38), standoff_m=0.08, speed_m_s=0.04,
                                force_n=1.0, hold_s=3.0, end_effector="camera_probe", cloud_file=None,
                                blade_mesh=str(stl), eta_deg=[0.5, 25.1])
    lm = load_mission_text(text, str(tmp_path / "picked.yaml"), tmp_path)
    m = lm.mission
    assert [ph.type for ph in m.phases] == ["hover"] + ["rotate", "approach", "hold_contact", "release"] * 2
    assert m.scene.task is not None and m.scene.task.kind == "blade"
    appr = m.phases[6]
    assert np.allclose(appr.target.point_m, (1.01, -0.40, 1.32)) and m.phases[5].eta_deg == 25.1


class _FakeScene:
    def __init__(self) -> None:
        self.nodes: dict = {}

    def add_icosphere(self, name: str, **kw):
        import types

        self.nodes[name] = h = types.SimpleNamespace(visible=True, position=kw.get("position"), **kw)
        return h


def test_reference_marker_hidden_while_no_flight_controller_tracks_one():
    """A stand-mounted twin (no flight controller) has no reference to draw: the orange marker
    must not stay at the last hover reference; it comes back with the next flying twin."""
    import time
    import types

    from aersom_twin.dashboard.runtime import LiveTwin
    from aersom_twin.dashboard.scene import SceneSync
    from aersom_twin.dashboard.twin_setup import LiveSetup
    from aersom_twin.sim import ModelConfig, Twin, TwinConfig

    setup = LiveSetup(default_scene=False)
    live = LiveTwin(setup.make_twin)
    scene = _FakeScene()
    sync = SceneSync(types.SimpleNamespace(scene=scene), live)

    def draw() -> None:  # what the scene loop does with each new snapshot
        snap = live._take_snapshot(time.perf_counter(), 1.0)
        sync._show_reference(snap.extra.get("reference_p_IB"))

    draw()
    marker = scene.nodes["/targets/reference"]
    assert marker.visible and np.allclose(marker.position, setup.hover_p_IB)

    stand = Twin(TwinConfig(model=ModelConfig(end_effector="gripper", arm_type="soft")))
    stand.reset(0, on_stand=True)
    assert stand.flight is None and stand.flight_reference is not None  # a reference nobody tracks
    live.replace_twin(stand)
    draw()
    assert not marker.visible

    live.replace_twin(setup.make_twin())
    draw()
    assert marker.visible and list(scene.nodes) == ["/targets/reference"]
