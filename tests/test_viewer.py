"""The browser viewer: every endpoint, bad requests, path traversal, and a
real headless Chromium that turns the disk and changes the palette."""

import shutil
import socket
import subprocess
import threading
import time

import numpy as np
import pytest
from starlette.testclient import TestClient

from protodisk import ic
from protodisk.viewer import create_app


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("viewer_run")
    for k, seed in enumerate((1, 2)):
        snap = ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=3000, seed=seed)
        snap.time = 16.0 * k
        snap.save(folder / "snapshots" / f"snapshot_{k:05d}.h5")
    (folder / "secret.txt").write_text("not for the web")
    return folder


@pytest.fixture(scope="module")
def client(run_dir):
    return TestClient(create_app(run_dir))


def test_snapshots_list_times_and_bodies(client):
    listing = client.get("/api/snapshots").json()
    assert [s["index"] for s in listing] == [0, 1]
    assert listing[1]["time_years"] == pytest.approx(16.0 / (2 * np.pi))
    assert len(listing[0]["planets"]) == 1 and len(listing[0]["star"]) == 3
    assert "temperature" in listing[0]["arrays"]


def test_render_gives_8_bit_values_with_their_limits(client):
    response = client.get("/api/render", params={"snapshot": 1, "pixels": 64, "width": 60})
    assert response.status_code == 200
    values = np.frombuffer(response.content, dtype=np.uint8).reshape(64, 64)
    assert values.max() == 255 and values[32, 32] > 0 and values[0, 0] == 0
    assert float(response.headers["X-Low"]) < float(response.headers["X-High"])
    edge = client.get(
        "/api/render",
        params={"snapshot": 0, "pixels": 64, "look": "0,1,0", "up": "0,0,1", "scale": "linear"},
    )
    assert edge.status_code == 200 and edge.content != response.content
    hot = client.get(
        "/api/render",
        params={"pixels": 64, "select": "temperature:100:5000", "quantity": "temperature"},
    )
    assert hot.status_code == 200
    members = client.get("/api/render", params={"pixels": 64, "members": 0})
    assert members.status_code == 200


def test_palettes_are_256_colours(client):
    palettes = client.get("/api/palettes").json()
    assert "wrbb" in palettes and all(len(p) == 768 for p in palettes.values())


@pytest.mark.parametrize(
    ("params", "status", "words"),
    [
        ({"snapshot": 7}, 404, "snapshot"),
        ({"snapshot": "-1"}, 404, "snapshot"),
        ({"pixels": 0}, 400, "pixels"),
        ({"pixels": 100000}, 400, "pixels"),
        ({"center": "nan,0,0"}, 400, "center"),
        ({"center": "1,2"}, 400, "center"),
        ({"quantity": "colour"}, 400, "quantity"),
        ({"scale": "cubic"}, 400, "scale"),
        ({"look": "0,0,0"}, 400, "look_along"),
        ({"select": "temperature:hot:cold"}, 400, "select"),
        ({"members": 5}, 400, "members"),
    ],
)
def test_bad_requests_get_4xx_with_a_message_and_the_server_goes_on(client, params, status, words):
    response = client.get("/api/render", params={"pixels": 32, **params})
    assert response.status_code == status
    assert words in response.json()["error"]
    assert client.get("/api/render", params={"pixels": 32}).status_code == 200


def test_stale_requests_are_answered_without_rendering(client):
    fresh = client.get("/api/render", params={"pixels": 32, "client": "a", "seq": 5})
    assert fresh.status_code == 200
    stale = client.get("/api/render", params={"pixels": 32, "client": "a", "seq": 4})
    assert stale.status_code == 409


@pytest.mark.parametrize(
    "path",
    [
        "/static/../secret.txt",
        "/static/%2e%2e/%2e%2e/secret.txt",
        "/static/..%2fsecret.txt",
        "/secret.txt",
        "/snapshots/snapshot_00000.h5",
        "/static/../../../etc/passwd",
    ],
)
def test_nothing_outside_the_page_is_served(client, path):
    response = client.get(path)
    assert response.status_code == 404
    assert b"not for the web" not in response.content


def test_the_page_and_its_script_are_served(client):
    page = client.get("/")
    assert page.status_code == 200 and "<canvas" in page.text
    script = client.get("/static/viewer.js")
    assert script.status_code == 200 and "viewerState" in script.text
    assert "http" not in page.text.replace("http-equiv", "")  # no CDN: works offline


def chromium() -> tuple[str, str] | None:
    """Debian's chromium and chromedriver, installed with apt-get when missing."""
    if not (shutil.which("chromium") and shutil.which("chromedriver")):
        if shutil.which("apt-get"):
            subprocess.run(
                ["apt-get", "install", "-y", "-q", "chromium", "chromium-driver"],
                capture_output=True,
                timeout=600,
            )
    browser, driver = shutil.which("chromium"), shutil.which("chromedriver")
    return (browser, driver) if browser and driver else None


@pytest.fixture(scope="module")
def browser(run_dir):
    found = chromium()
    if found is None:
        pytest.skip("Debian's chromium and chromium-driver could not be installed here")
    import uvicorn
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(create_app(run_dir), port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    options = webdriver.ChromeOptions()
    options.binary_location = found[0]
    for flag in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-dev-shm-usage",
    ):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(found[1]), options=options)
    driver.get(f"http://127.0.0.1:{port}/")
    yield driver
    driver.quit()
    server.should_exit = True
    thread.join(timeout=10)


def wait_for(driver, condition: str, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if driver.execute_script(f"return {condition};"):
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {condition}")


PIXELS = """
const data = document.getElementById('view').getContext('2d')
    .getImageData(0, 0, 640, 640).data;
let lit = 0, sum = 0;
for (let i = 0; i < data.length; i += 4) {
  if (data[i] + data[i + 1] + data[i + 2] > 30) lit++;
  sum = (sum * 31 + data[i] + 7 * data[i + 1] + 13 * data[i + 2]) % 1000000007;
}
return [lit, sum];
"""


def test_a_real_browser_shows_turns_and_recolours_the_disk(browser):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.support.ui import Select

    wait_for(browser, "window.viewerState && window.viewerState.renders >= 1")
    lit, face_on = browser.execute_script(PIXELS)
    assert lit > 20_000, "the canvas is blank"
    renders = browser.execute_script("return window.viewerState.renders;")
    canvas = browser.find_element("id", "view")
    ActionChains(browser).move_to_element(canvas).click_and_hold().move_by_offset(
        0, 120
    ).release().perform()
    wait_for(browser, f"window.viewerState.renders > {renders} && !window.viewerState.pending")
    _, turned = browser.execute_script(PIXELS)
    assert turned != face_on, "dragging did not change the image"
    renders = browser.execute_script("return window.viewerState.renders;")
    Select(browser.find_element("id", "palette")).select_by_value("viridis")
    time.sleep(0.5)
    _, recoloured = browser.execute_script(PIXELS)
    assert recoloured != turned, "the palette did not change the pixels"
    assert browser.execute_script("return window.viewerState.renders;") == renders
