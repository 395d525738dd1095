"""Screenshots of a meshcat page in headless Chromium (software WebGL).

With selenium and chromedriver the page is polled until its scene has loaded;
without them Chromium's one-shot ``--screenshot`` is used. A :class:`Chromium`
kept open renders many screenshots without starting Chromium each time.
selenium is imported only when a screenshot is taken.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ftrobot.exceptions import ViewerError
from ftrobot.files import atomic_write_bytes, check_output_file


def find_chromium() -> str:
    """Path of a Chromium binary (``$FTROBOT_CHROMIUM``, ``chromium``, ...).

    Raises:
        ViewerError: None found (says how to install one).
    """
    env = os.environ.get("FTROBOT_CHROMIUM")
    candidates = [env] if env else []
    candidates += ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"]
    for name in candidates:
        found = shutil.which(name)
        if found:
            return found
    raise ViewerError(
        "no Chromium found for screenshots: apt-get install chromium "
        "(or set FTROBOT_CHROMIUM to a Chrome/Chromium binary)"
    )


_CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
)

# Number of meshes in the page's meshcat scene (None before the viewer exists).
_COUNT_MESHES_JS = """
if (typeof viewer === 'undefined' || !viewer.scene) { return null; }
let n = 0;
viewer.scene.traverse(o => { if (o.isMesh || o.isPoints) { n += 1; } });
viewer.set_dirty();
return n;
"""


def screenshot_url(
    url: str, path: str | Path, width: int = 800, height: int = 600, timeout: float = 40.0
) -> Path:
    """Render a meshcat page in headless Chromium (software WebGL) and save a PNG.

    With selenium and chromedriver installed, the page is polled until its
    scene holds meshes and has stopped changing for half a second; without
    them Chromium's one-shot ``--screenshot`` is used with a fixed virtual-time
    budget, which can miss a slow scene. Chromium's profile, cache and
    temporary files go to a temporary folder that is removed afterwards; the
    PNG is written there and then moved to ``path`` atomically (see
    :mod:`ftrobot.files`).

    Inside ``with Chromium():`` the page is rendered in that open browser
    instead of a new one (see :class:`Chromium`), in the same way.

    Args:
        url: An ``http://`` or ``file://`` address.
        path: Output PNG.
        width: Window width [px].
        height: Window height [px].
        timeout: Give up after this long [s].

    Raises:
        OutputPathError: ``path`` is a directory, a device, or in a missing folder.
        ViewerError: No Chromium, or it failed or timed out.
    """
    check_output_file(path)
    shared = _CURRENT.get()
    if shared is not None:
        atomic_write_bytes(path, shared.render(url, (width, height), timeout))
        return Path(path)
    binary = find_chromium()
    driver = _chromedriver()
    with tempfile.TemporaryDirectory(prefix="ftrobot-chromium-") as tmp:
        shot = Path(tmp) / "screenshot.png"
        env, flags = _environment(tmp, width, height)
        if driver:
            browser = _start(binary, driver, flags, env)
            try:
                shot.write_bytes(_render(browser, url, (width, height), timeout))
            finally:
                browser.quit()
        else:
            _oneshot_screenshot(binary, flags, env, url, shot, timeout)
        if not shot.is_file() or shot.stat().st_size == 0:
            raise ViewerError(f"Chromium wrote no screenshot of {url}")
        atomic_write_bytes(path, shot.read_bytes())
    return Path(path)


_CURRENT: contextvars.ContextVar[Chromium | None] = contextvars.ContextVar(
    "ftrobot_chromium", default=None
)


class Chromium:
    """A headless Chromium kept open for many screenshots (needs selenium and chromedriver).

    Starting Chromium takes seconds; a script that takes many pictures can
    start it once. Inside ``with Chromium():`` (or :meth:`in_use`) every
    :func:`screenshot_url` of the same thread, and so
    :meth:`ArmViewer.screenshot <ftrobot.viewer.ArmViewer.screenshot>` and
    ``ftrobot view --screenshot`` run through :func:`ftrobot.cli.main`,
    renders its page in this browser, with the same wait for the scene::

        with Chromium():
            for q in configurations:
                viewer.show(q)
                viewer.screenshot(f"arm-{i}.png")

    Each picture loads its page afresh. Chromium's profile, cache and
    temporary files go to a temporary folder that :meth:`close` removes.

    Attributes:
        driver: The ``selenium`` Chrome ``WebDriver``.

    Raises:
        ViewerError: No Chromium, no selenium or chromedriver, or Chromium did not start.
    """

    def __init__(self) -> None:
        binary = find_chromium()
        driver = _chromedriver()
        if driver is None:
            raise ViewerError(
                "a shared Chromium needs selenium and chromedriver: "
                "pip install selenium; apt-get install chromium-driver"
            )
        self._tmp = tempfile.TemporaryDirectory(prefix="ftrobot-chromium-")
        try:
            env, flags = _environment(self._tmp.name, 800, 600)
            self.driver: Any = _start(binary, driver, flags, env)
        except BaseException:
            self._tmp.cleanup()
            raise
        self._size = (800, 600)

    def render(self, url: str, size: tuple[int, int] = (800, 600), timeout: float = 40.0) -> bytes:
        """Load ``url``, wait for its meshcat scene as :func:`screenshot_url` does; the PNG bytes.

        The browser is left on a blank page.

        Raises:
            ViewerError: Chromium failed, or the scene did not load within ``timeout`` [s].
        """
        from selenium.common.exceptions import WebDriverException

        if self.driver is None:
            raise ViewerError("this Chromium is closed")
        if size != self._size:
            try:
                self.driver.set_window_size(*size)
            except WebDriverException as e:
                raise ViewerError(f"Chromium failed to render {url}: {e.msg}") from e
            self._size = size
        try:
            return _render(self.driver, url, size, timeout)
        finally:
            # An animated scene left open would keep rendering on the CPU.
            with contextlib.suppress(WebDriverException):
                self.driver.get("about:blank")

    @contextlib.contextmanager
    def in_use(self) -> Iterator[Chromium]:
        """Within the block, :func:`screenshot_url` renders in this browser (it stays open)."""
        token = _CURRENT.set(self)
        try:
            yield self
        finally:
            _CURRENT.reset(token)

    def close(self) -> None:
        """Quit Chromium and remove its folder (idempotent)."""
        driver, self.driver = self.driver, None
        try:
            if driver is not None:
                driver.quit()
        finally:
            self._tmp.cleanup()

    def __enter__(self) -> Chromium:
        self._token = _CURRENT.set(self)
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            _CURRENT.reset(self._token)
        finally:
            self.close()


def _chromedriver() -> str | None:
    """chromedriver's path when it and selenium are installed."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return None
    return shutil.which("chromedriver")


def _environment(tmp: str, width: int, height: int) -> tuple[dict[str, str], list[str]]:
    """Chromium's environment and flags with its profile and temporary files in ``tmp``."""
    env = dict(os.environ, TMPDIR=tmp, XDG_CONFIG_HOME=tmp, XDG_CACHE_HOME=tmp)
    flags = [*_CHROMIUM_FLAGS, f"--user-data-dir={tmp}/profile"]
    flags.append(f"--window-size={width},{height}")
    return env, flags


def _start(binary: str, driver_path: str, flags: list[str], env: dict[str, str]) -> Any:
    from selenium import webdriver
    from selenium.common.exceptions import WebDriverException
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    real = Path("/usr/lib/chromium/chromium")  # Debian's /usr/bin/chromium is a wrapper script
    options.binary_location = (
        str(real) if binary == "/usr/bin/chromium" and real.is_file() else binary
    )
    for flag in flags:
        options.add_argument(flag)
    try:
        return webdriver.Chrome(options=options, service=Service(driver_path, env=env))
    except WebDriverException as e:
        raise ViewerError(f"cannot start Chromium through chromedriver: {e.msg}") from e


def _render(browser: Any, url: str, size: tuple[int, int], timeout: float) -> bytes:
    """Load ``url`` in ``browser``, wait until its scene is stable; the PNG bytes."""
    from selenium.common.exceptions import WebDriverException

    width, height = size
    try:
        # --window-size sizes the window, not the page: fix the page size.
        metrics = {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False}
        browser.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", metrics)
        browser.set_page_load_timeout(timeout)
        browser.get(url)
        deadline = time.monotonic() + timeout
        last, stable_since = -1, time.monotonic()
        while True:
            count = browser.execute_script(_COUNT_MESHES_JS)
            now = time.monotonic()
            if count != last:
                last, stable_since = count, now
            elif count and now - stable_since > 0.5:
                break
            if now > deadline:
                raise ViewerError(f"the meshcat scene at {url} did not load within {timeout:.0f} s")
            time.sleep(0.1)
        time.sleep(0.2)  # a few more frames
        png: bytes = browser.get_screenshot_as_png()
    except WebDriverException as e:
        raise ViewerError(f"Chromium failed to render {url}: {e.msg}") from e
    if not png:
        raise ViewerError(f"Chromium wrote no screenshot of {url}")
    return png


def _oneshot_screenshot(
    binary: str, flags: list[str], env: dict[str, str], url: str, out: Path, timeout: float
) -> None:
    cmd = [binary, *flags, "--virtual-time-budget=2000", f"--screenshot={out}", url]
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired as e:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        raise ViewerError(f"Chromium timed out rendering {url}") from e
    if proc.returncode != 0:
        tail = err.decode(errors="replace").strip().splitlines()[-1:] or [""]
        raise ViewerError(f"Chromium failed to render {url} (exit {proc.returncode}): {tail[0]}")
