"""Screenshots of a meshcat page in headless Chromium (software WebGL).

With selenium and chromedriver the page is polled until its scene has loaded;
without them Chromium's one-shot ``--screenshot`` is used. selenium is
imported only when a screenshot is taken.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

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
    binary = find_chromium()
    driver = shutil.which("chromedriver")
    with tempfile.TemporaryDirectory(prefix="ftrobot-chromium-") as tmp:
        shot = Path(tmp) / "screenshot.png"
        env = dict(os.environ, TMPDIR=tmp, XDG_CONFIG_HOME=tmp, XDG_CACHE_HOME=tmp)
        flags = [*_CHROMIUM_FLAGS, f"--user-data-dir={tmp}/profile"]
        flags.append(f"--window-size={width},{height}")
        try:
            import selenium  # noqa: F401
        except ImportError:
            driver = None
        if driver:
            _selenium_screenshot(binary, driver, flags, env, url, shot, (width, height), timeout)
        else:
            _oneshot_screenshot(binary, flags, env, url, shot, timeout)
        if not shot.is_file() or shot.stat().st_size == 0:
            raise ViewerError(f"Chromium wrote no screenshot of {url}")
        atomic_write_bytes(path, shot.read_bytes())
    return Path(path)


def _selenium_screenshot(
    binary: str,
    driver_path: str,
    flags: list[str],
    env: dict[str, str],
    url: str,
    out: Path,
    size: tuple[int, int],
    timeout: float,
) -> None:
    width, height = size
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
        browser = webdriver.Chrome(options=options, service=Service(driver_path, env=env))
    except WebDriverException as e:
        raise ViewerError(f"cannot start Chromium through chromedriver: {e.msg}") from e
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
        browser.save_screenshot(str(out))
    except WebDriverException as e:
        raise ViewerError(f"Chromium failed to render {url}: {e.msg}") from e
    finally:
        browser.quit()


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
