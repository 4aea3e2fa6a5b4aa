"""The Meshcat replay written by `afp-drake simulate` opens in a real browser with no
network, draws the robot and the blade, and logs no errors.

Headless Chromium and ChromeDriver come from Debian's `chromium` and `chromium-driver`;
when they are missing the fixture installs them (CI runs as root with the package
registries), and the test is skipped with the reason only where that is impossible.
"""

import io
import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from afp_drake.cli import main

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


def _ensure_chromium() -> str | None:
    """Returns None when Chromium and its driver are usable, else why not."""
    if Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists():
        return None
    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        return "chromium/chromium-driver missing and cannot be installed (not root or no apt)"
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update"], ["apt-get", "install", "-y", "chromium", "chromium-driver"]):
        try:
            subprocess.run(cmd, check=True, capture_output=True, timeout=900, env=env)
        except (subprocess.SubprocessError, OSError) as e:
            return f"installing chromium failed: {' '.join(cmd)}: {e}"
    if Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists():
        return None
    return "chromium installed but not at /usr/bin"


@pytest.fixture(scope="module")
def browser():
    why = _ensure_chromium()
    if why:
        pytest.skip(why)
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1280,800",
        "--use-gl=swiftshader",
        "--enable-unsafe-swiftshader",
        # No network: every host name fails to resolve, no proxy can be reached.
        "--host-resolver-rules=MAP * ~NOTFOUND",
        "--proxy-server=http://127.0.0.1:9",
    ):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.execute_cdp_cmd("Network.enable", {})
    driver.execute_cdp_cmd(
        "Network.emulateNetworkConditions",
        {"offline": True, "latency": 0, "downloadThroughput": 0, "uploadThroughput": 0},
    )
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay")
    code = main(["simulate", "--duration", "1.0", "--out", str(out), "--quiet", "--allow-empty"])
    assert code == 0
    path = out / "replay.html"
    assert path.exists() and path.stat().st_size > 1_000_000
    return path


def _foreground_share(png: bytes) -> float:
    """Share of pixels that stand out from the background (a vertical gradient): those
    far from their row's median colour."""
    import matplotlib.image

    img = matplotlib.image.imread(io.BytesIO(png), format="png")[:, :, :3] * 255.0
    background = np.median(img, axis=1, keepdims=True)
    differs = np.abs(img - background).max(axis=2) > 30.0
    return float(differs.mean())


def _cell_share(png: bytes) -> float:
    """Share of the frame taken by the box around what stands out from the background
    (2nd to 98th percentile of those pixels' rows and columns)."""
    import matplotlib.image

    img = matplotlib.image.imread(io.BytesIO(png), format="png")[:, :, :3] * 255.0
    differs = np.abs(img - np.median(img, axis=1, keepdims=True)).max(axis=2) > 30.0
    rows, cols = np.nonzero(differs)
    if len(rows) < 100:
        return 0.0
    (r0, r1), (c0, c1) = np.percentile(rows, [2, 98]), np.percentile(cols, [2, 98])
    return float((r1 - r0) * (c1 - c0) / differs.size)


def test_replay_draws_robot_and_blade_offline_without_errors(browser, replay, tmp_path):
    browser.get(replay.as_uri())
    names: list[str] = []
    deadline = time.time() + 60
    while time.time() < deadline:
        names = browser.execute_script(
            "if (typeof viewer === 'undefined') return [];"
            "var out = []; viewer.scene.traverse(function (o) { if (o.name) out.push(o.name); });"
            "return out;"
        )
        if "lwa4p" in names and "part" in names:
            break
        time.sleep(0.5)
    assert "lwa4p" in names, "the robot is in the scene tree"
    assert "part" in names and "part_visual" in names, "the blade is in the scene tree"
    assert "afp_head" in names, "the AFP head is in the scene tree"
    time.sleep(2.0)  # let the animation draw a few frames
    png = browser.get_screenshot_as_png()
    (tmp_path / "replay.png").write_bytes(png)
    share = _foreground_share(png)
    assert share > 0.02, f"robot and blade cover {100 * share:.1f} % of the frame"
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors
    # The animation controls (play, pause, time) are shown when the page opens.
    assert browser.execute_script("return viewer.gui.closed") is False
    assert browser.execute_script("return viewer.animator.folder.closed") is False
    assert browser.execute_script("return viewer.gui.__folders['Scene'].closed") is True
    # The first view frames the arm and the part (controls hidden for the measurement).
    browser.execute_script("viewer.gui.domElement.style.display = 'none'")
    time.sleep(0.5)
    framed = browser.get_screenshot_as_png()
    (tmp_path / "replay_framed.png").write_bytes(framed)
    assert _cell_share(framed) >= 0.40, f"the cell takes {100 * _cell_share(framed):.0f} %"
