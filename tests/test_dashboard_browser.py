"""The dashboard in a real browser (Debian chromium through Playwright, software WebGL):
``aersom-twin serve`` on a free 127.0.0.1 port, the scene drawn with the robot, a short mission
launched from the GUI to completion with its recording in the index, a point cloud uploaded and
fitted, and a contact point added by clicking the drawn surface."""

from __future__ import annotations

import io
import shutil
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from aersom_twin.dashboard.browser import CHROMIUM, ServeProcess, chromium_page, chromium_page_beside
from aersom_twin.dashboard.twin_setup import LiveSetup
from aersom_twin.params import PAPER_ROBOT

pytestmark = pytest.mark.skipif(shutil.which(CHROMIUM) is None, reason="Debian chromium not installed")
pytest.importorskip("playwright.sync_api")


def canvas_pixels(png: bytes, gui_width_px: int = 350) -> np.ndarray:
    """The screenshot's 3D-canvas part (left of the GUI panel) as (H, W, 3) uint8."""
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    return img[60:-60, 40 : img.shape[1] - gui_width_px]


def scene_coverage(img: np.ndarray) -> float:
    """Fraction of pixels that differ clearly from the background (the most common colour):
    geometry drawn by WebGL, not a blank canvas."""
    flat = img.reshape(-1, 3).astype(int)
    colors, counts = np.unique(flat // 8, axis=0, return_counts=True)
    bg = colors[np.argmax(counts)] * 8
    diff = np.abs(flat - bg).sum(axis=1)
    return float(np.mean(diff > 60))


SHORT_MISSION = """mission: short_hover
robot: {mount: flying, start: {position_m: [0, 0, 1.4]}}
phases:
  - {type: hover, duration_s: 0.6}
  - {type: rotate, eta_deg: 10, timeout_s: 5}
"""

# Software WebGL on a loaded 2-core machine draws a frame in 0.2-0.8 s and stalls up to 9 s while
# the scene loads, and slower still beside other work; a click waits for the page: every action and
# every wait for text gets 90 s (Playwright's default is 30 s).
SLOW_BROWSER_TIMEOUT_MS = 90_000

# The default camera looks at this point: a patch through it lies under the canvas centre.
CAMERA_LOOK_AT = LiveSetup(PAPER_ROBOT, default_scene=False).camera_look_at


def patch_xyz(center, n: int = 45, size_m: float = 0.5) -> str:
    """A curved patch (cylinder of radius 1 m about z) through ``center``, facing -x, XYZ text."""
    y, z = np.meshgrid(np.linspace(-size_m / 2, size_m / 2, n), np.linspace(-size_m / 2, size_m / 2, n))
    x = 1.0 - np.sqrt(1.0 - y**2)
    P = np.stack([x.ravel(), y.ravel(), z.ravel()], 1) + np.asarray(center)
    return "\n".join(f"{a:.6f} {b:.6f} {c:.6f}" for a, b, c in P) + "\n"


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    root = tmp_path_factory.mktemp("serve")
    missions, recordings = root / "missions", root / "recordings"
    missions.mkdir()
    recordings.mkdir()
    (missions / "a_short.yaml").write_text(SHORT_MISSION)
    sp = ServeProcess(missions=missions, recordings=recordings, extra=["--max-upload-mb", "0.5"])
    try:
        sp.wait_ready()
        sp.root, sp.missions, sp.recordings = root, missions, recordings
        yield sp
    finally:
        sp.stop()


@pytest.fixture(scope="module")
def page(served):
    with chromium_page(served.url, width=820, height=560) as pg:
        pg.set_default_timeout(SLOW_BROWSER_TIMEOUT_MS)
        pg.get_by_text("Sim time").first.wait_for(timeout=SLOW_BROWSER_TIMEOUT_MS)
        yield pg


def wait_text(page, text: str):
    """Wait until a visible element shows ``text`` (hidden tabs keep theirs in the DOM)."""
    page.get_by_text(text).filter(visible=True).first.wait_for(timeout=SLOW_BROWSER_TIMEOUT_MS)


def sim_time(page) -> float:
    import re

    body = page.inner_text("body")
    m = re.search(r"Sim time\s+([0-9.]+)\s*s", body)
    assert m, "status panel shows no sim time"
    return float(m.group(1))


def upload(page, path: Path) -> None:
    with page.expect_file_chooser() as fc:
        page.get_by_role("button", name="Upload cloud").click()
    fc.value.set_files(str(path))


def test_scene_shows_the_robot(page):
    # meshes arrive after the GUI and a software renderer draws them late on a busy machine:
    # look again until the robot and the sample cloud are drawn (a blank canvas stays near 0 %)
    deadline = time.monotonic() + 40.0
    while True:
        png = page.screenshot()
        img = canvas_pixels(png)
        cov = scene_coverage(img)
        if cov > 0.02 or time.monotonic() > deadline:
            break
        time.sleep(1.0)
    Path("/tmp/aersom_dashboard_scene.png").write_bytes(png)
    assert cov > 0.02, f"canvas looks blank: only {cov:.2%} of it differs from the background"
    # lit 3D geometry: many distinct shades, not a flat fill
    assert len(np.unique(img.reshape(-1, 3) // 16, axis=0)) > 20
    # the default scene has the sample cloud loaded
    page.get_by_role("tab", name="Perception").click()
    wait_text(page, "blade_d435i.ply")


def test_a_second_tab_sees_the_same_twin_and_closing_it_stops_nothing(page, served):
    second = page.context.new_page()
    opened = time.monotonic()
    second.goto(served.url)
    second.get_by_text("Sim time").first.wait_for(timeout=SLOW_BROWSER_TIMEOUT_MS)
    time.sleep(1.0)
    # one shared twin: the second tab's clock reaches the first's (a browser busy rendering the
    # scene in software shows the shared clock late, by seconds on a loaded machine), and gets
    # there sooner than a twin of its own, started at 0 when the tab opened, could have (the twin
    # runs at real time); the first tab's display then reaches the second's reading
    t1a = sim_time(page)
    deadline = time.monotonic() + 15.0
    while (t2 := sim_time(second)) < t1a - 0.6 and time.monotonic() < deadline:
        time.sleep(0.25)
    assert t2 >= t1a - 0.6
    assert t2 > 1.1 * (time.monotonic() - opened) + 0.6, "the second tab's clock is one started when it opened"
    deadline = time.monotonic() + 15.0
    while (t1b := sim_time(page)) < t2 - 0.6 and time.monotonic() < deadline:
        time.sleep(0.25)
    assert t2 - 0.6 <= t1b <= t2 + 20.0
    second.close()
    page.bring_to_front()  # the tests after this one click on it
    time.sleep(1.0)
    assert sim_time(page) > t1b


def test_mission_launched_from_the_gui_completes_and_is_recorded(page, served):
    page.get_by_role("tab", name="Mission").click()
    wait_text(page, "valid")
    page.get_by_role("button", name="Launch").click()
    wait_text(page, "Mission completed")
    assert list(served.recordings.glob("*_short_hover.mcap"))
    page.get_by_role("tab", name="Recordings").click()
    wait_text(page, "short_hover")
    assert "completed" in page.inner_text("body")


def test_a_viewer_token_watches_but_cannot_launch(page, served):
    # a browser of its own: its own cookies, and one page drawing at a time
    with chromium_page_beside(page, served.viewer_url, width=820, height=560,
                              timeout_ms=SLOW_BROWSER_TIMEOUT_MS) as viewer:
        viewer.get_by_text("Sim time").first.wait_for(timeout=SLOW_BROWSER_TIMEOUT_MS)  # the viewer sees the live twin
        before = sorted(served.recordings.glob("*.mcap"))
        viewer.get_by_role("tab", name="Mission").click()
        viewer.get_by_role("button", name="Launch").click()
        wait_text(viewer, "a viewer cannot act")
        time.sleep(1.5)
        assert sorted(served.recordings.glob("*.mcap")) == before  # nothing was launched
        assert "refused" in served.log()
    with pytest.raises(urllib.error.HTTPError) as err:  # and without any token the page is refused
        urllib.request.urlopen(served.base_url, timeout=10)
    assert err.value.code == 401


def test_bad_uploads_notify_and_the_twin_keeps_running(page, served):
    page.get_by_role("tab", name="Perception").click()
    t0 = sim_time(page)
    bad = served.root / "bad.ply"
    bad.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\nthis is not a number\n")
    upload(page, bad)
    wait_text(page, "bad.ply:")
    big = served.root / "big.xyz"
    big.write_text("0.1 0.2 0.3\n" * 50_000)  # 0.6 MB > the 0.5 MB limit of this server
    upload(page, big)
    wait_text(page, "upload limit")
    time.sleep(0.5)
    assert sim_time(page) > t0


def test_upload_fit_and_click_the_surface(page, served):
    cloud = served.root / "patch.xyz"
    cloud.write_text(patch_xyz(CAMERA_LOOK_AT))
    page.get_by_role("tab", name="Perception").click()
    t0 = time.perf_counter()
    upload(page, cloud)
    wait_text(page, "upload patch.xyz")
    t1 = time.perf_counter()
    page.get_by_role("button", name="Fit NURBS").click()
    wait_text(page, "Fitted")
    t2 = time.perf_counter()
    page.get_by_role("tab", name="Contacts").click()
    time.sleep(1.0)
    vp = page.viewport_size
    page.mouse.click(vp["width"] / 2, vp["height"] / 2)
    wait_text(page, "Added point 1")
    print(f"upload {t1 - t0:.1f} s, fit {t2 - t1:.1f} s, click {time.perf_counter() - t2:.1f} s")
    assert "(none)" not in page.inner_text("body").split("Contact points")[1][:40]
