"""Drive the dashboard from a real browser: start ``aersom-twin serve`` in a subprocess on a
free 127.0.0.1 port, and open it in Debian's chromium through Playwright (headless, no sandbox,
software WebGL: ``CHROMIUM_ARGS``). Used by the browser test and the dashboard benchmark; needs
the ``test`` extra (playwright) only when a browser is opened."""

from __future__ import annotations

import contextlib
import os
import secrets
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
]


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ServeProcess:
    """``aersom-twin serve`` as a child process behind an operator ``token`` (and a ``viewer_token``);
    ``url`` (with the operator token), ``viewer_url``, ``base_url`` (no token); ``log()`` its stderr so far."""

    def __init__(self, *, missions: Path, recordings: Path, port: int | None = None, extra: list[str] | None = None):
        self.port = port or free_port()
        self.token, self.viewer_token = secrets.token_urlsafe(16), secrets.token_urlsafe(16)
        self.base_url = f"http://127.0.0.1:{self.port}"
        self.url = f"{self.base_url}/?token={self.token}"
        self.viewer_url = f"{self.base_url}/?token={self.viewer_token}"
        self._log = tempfile.NamedTemporaryFile("w+", prefix="aersom-serve-", suffix=".log", delete=False)
        cmd = [sys.executable, "-m", "aersom_twin.cli", "serve", "--host", "127.0.0.1", "--port", str(self.port),
               "--missions", str(missions), "--recordings", str(recordings), f"--token={self.token}",
               f"--viewer-token={self.viewer_token}",  # '=': a token may start with '-'
 *(extra or [])]
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT, env=env)

    def wait_ready(self, timeout_s: float = 90.0) -> None:
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout_s:
            if self.proc.poll() is not None:
                raise RuntimeError(f"serve exited with {self.proc.returncode}:\n{self.log()}")
            if "dashboard at" in self.log():
                try:
                    urllib.request.urlopen(self.url, timeout=2).read(100)
                    return
                except OSError:
                    pass
            time.sleep(0.2)
        raise TimeoutError(f"serve not ready after {timeout_s} s:\n{self.log()}")

    def log(self) -> str:
        return Path(self._log.name).read_text(errors="replace")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        with contextlib.suppress(OSError):
            os.unlink(self._log.name)


def _page_in_own_browser(browser_type, stack: contextlib.ExitStack, url: str, width: int, height: int,
                         timeout_ms: float | None = None):
    """A page on ``url`` in a new headless chromium of ``browser_type`` with a fresh, empty profile,
    closed with ``stack``; ``timeout_ms``: the page's default timeout (Playwright's 30 s if None)."""
    profile = stack.enter_context(tempfile.TemporaryDirectory(prefix="aersom-chromium-"))
    ctx = browser_type.launch_persistent_context(
        profile, executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True,
        viewport={"width": width, "height": height},
    )
    stack.callback(ctx.close)
    page = ctx.new_page()
    if timeout_ms is not None:
        page.set_default_timeout(timeout_ms)
    page.goto(url)
    return page


@contextlib.contextmanager
def chromium_pages(url: str, n: int, *, width: int = 1280, height: int = 800) -> Iterator[list]:
    """``n`` Playwright pages on ``url``, each in its own headless chromium with a fresh, empty
    profile (a headless page that is not its browser's foreground page runs no animation frames,
    and Playwright's input waits for them: one browser per page keeps every page live)."""
    from playwright.sync_api import sync_playwright

    with contextlib.ExitStack() as stack:
        p = stack.enter_context(sync_playwright())
        yield [_page_in_own_browser(p.chromium, stack, url, width, height) for _ in range(n)]


@contextlib.contextmanager
def chromium_page(url: str, *, width: int = 1280, height: int = 800) -> Iterator[object]:
    """A Playwright page on ``url`` in headless chromium with a fresh, empty profile."""
    with chromium_pages(url, 1, width=width, height=height) as pages:
        yield pages[0]


@contextlib.contextmanager
def chromium_page_beside(page, url: str, *, width: int = 1280, height: int = 800,
                         timeout_ms: float | None = None) -> Iterator[object]:
    """A page on ``url`` in a chromium of its own (its own cookies: another user), from ``page``'s
    Playwright, while ``page`` waits behind a blank page of its browser: one page draws at a time
    (software WebGL on a few cores draws a dashboard frame in 0.2-0.8 s), and each browser's
    foreground page stays live. ``page`` is in front again afterwards; ``timeout_ms`` the new page's
    default timeout."""
    blank = page.context.new_page()
    blank.bring_to_front()
    try:
        with contextlib.ExitStack() as stack:
            yield _page_in_own_browser(page.context.browser.browser_type, stack, url, width, height, timeout_ms)
    finally:
        blank.close()
        page.bring_to_front()
