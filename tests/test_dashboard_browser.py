"""The dashboard in a real browser (Debian chromium through Playwright, software WebGL):
``aersom-twin serve`` on a free 127.0.0.1 port, the scene drawn with the robot, a short mission
launched from the GUI to completion with its recording in the index, a point cloud uploaded and
fitted, and a contact point added by clicking the drawn surface."""

from __future__ import annotations

import io
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from aersom_twin.dashboard.browser import CHROMIUM, ServeProcess, chromium_page

pytestmark = pytest.mark.skipif(shutil.which(CHROMIUM) is None, reason="Debian chromium not installed")
pytest.importorskip("playwright.sync_api")


def canvas_pixels(png: bytes, gui_width_px: int = 360) -> np.ndarray:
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


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    root = tmp_path_factory.mktemp("serve")
    missions, recordings = root / "missions", root / "recordings"
    missions.mkdir()
    recordings.mkdir()
    sp = ServeProcess(missions=missions, recordings=recordings)
    try:
        sp.wait_ready()
        sp.missions, sp.recordings = missions, recordings
        yield sp
    finally:
        sp.stop()


def wait_text(page, text: str, timeout_s: float = 30.0):
    page.get_by_text(text).first.wait_for(timeout=timeout_s * 1000)


def test_scene_shows_the_robot(served):
    with chromium_page(served.url) as page:
        wait_text(page, "Sim time", 60)
        time.sleep(3.0)  # meshes arrive after the GUI; let a few frames render
        img = canvas_pixels(page.screenshot())
        cov = scene_coverage(img)
        Path("/tmp/aersom_dashboard_scene.png").write_bytes(page.screenshot())
        assert cov > 0.02, f"canvas looks blank: only {cov:.2%} of it differs from the background"
        # the robot's colours: many distinct shades (lit 3D geometry), not a flat fill
        assert len(np.unique(img.reshape(-1, 3) // 16, axis=0)) > 20
