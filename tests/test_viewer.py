"""`twin view`: bad recordings and taken ports are one-line errors before anything is served, the
viewers listen on loopback only, and the web viewer, loaded in headless Chromium, shows the
recording's entities with no console error from the recording (issue 30)."""

import base64
import http.server
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from rerun.chunk import RrdReader

from model.arenas import CARDBOARD
from twin.api import SynchroDrive
from twin.recording import SIGNAL_COLOURS
from twin.viewer import DEFAULT_WEB_PORT, LOOPBACK, free_port, native_command

CHROMIUM = Path("/usr/bin/chromium")  # Debian's package (scripts/test.sh installs it for CI)
CHROMIUM_ARGS = ["--use-gl=angle", "--use-angle=swiftshader", "--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]
VIEWER_LOAD_S = 150.0  # the page, its 30 MB of wasm and the recording, on a software rasteriser
HEADLESS = dict(os.environ, DISPLAY="", WAYLAND_DISPLAY="", PYTHONUNBUFFERED="1")
ENTITIES = ("/world/robot", "/world/robot/visual_geometries/chassis/lower_plate", "/world/robot/joints/root",
            "/world/robot/joints/head", "/world/robot/head/sonar/1", "/world/arena/wall_north",
            "/signals/drive/command", "/signals/steering/position")


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """A short recorded run in the rectangle: the robot, the arena, sonar beams, the chips."""
    path = tmp_path_factory.mktemp("viewer") / "recording.rrd"
    with SynchroDrive(arena="rectangle", seed=2, record=path) as robot:
        robot.turn_head(0.8)
        robot.drive(0.15)
        robot.read_magnetometer()
    return path


def _entities(path: Path) -> set[str]:
    return {chunk.entity_path for chunk in RrdReader(path).stream().to_chunks()}


def _view(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cli", "view", *args], env=HEADLESS, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


class _Holder:
    """Another program's web server answering on a loopback port (as the probe's did)."""

    def __init__(self, port: int):
        self.server = http.server.HTTPServer((LOOPBACK, port), http.server.SimpleHTTPRequestHandler)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def _text(path: Path, _: Path) -> None:
    path.write_text("this is a note, not a recording\n")


def _empty(path: Path, _: Path) -> None:
    path.write_bytes(b"")


def _garbled(path: Path, good: Path) -> None:
    """Rerun's file header, then bytes that are no message."""
    path.write_bytes(good.read_bytes()[:12] + bytes(range(256)) * 64)


def _truncated(path: Path, good: Path) -> None:
    data = good.read_bytes()
    path.write_bytes(data[:len(data) // 3])


BAD_RECORDINGS = [
    ("a text file named .rrd", _text, "is not a Rerun recording (an .rrd file begins with RRF"),
    ("an empty .rrd", _empty, "is empty, not a Rerun recording"),
    ("a header then garbage", _garbled, "is a damaged Rerun recording: "),
    ("a recording cut short", _truncated, "is a damaged Rerun recording: "),
]


@pytest.mark.parametrize("name, make, message", BAD_RECORDINGS, ids=[row[0] for row in BAD_RECORDINGS])
def test_a_bad_recording_is_a_one_line_error_before_anything_is_served(tmp_path, recording, name, make, message):
    bad = tmp_path / "bad.rrd"
    make(bad, recording)
    port = free_port()
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "cli", "view", str(bad), "--web", "--port", str(port)], env=HEADLESS,
                          capture_output=True, text=True, timeout=60)
    assert time.monotonic() - started < 60
    assert done.returncode == 2, (name, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twin: error: ") and message in lines[0], (name, done.stderr)
    assert done.stdout == ""  # no address printed: nothing was served
    with pytest.raises(OSError):
        socket.create_connection((LOOPBACK, port), timeout=1).close()


def test_a_named_port_another_program_holds_is_refused_with_its_number(tmp_path, recording):
    port = free_port()
    holder = _Holder(port)
    try:
        done = subprocess.run([sys.executable, "-m", "cli", "view", str(recording), "--web", "--port", str(port)],
                              env=HEADLESS, capture_output=True, text=True, timeout=60)
    finally:
        holder.close()
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == (f"twin: error: port {port} on 127.0.0.1 is in use by another program: "
                                   "name a free one with --port")
    assert done.stdout == ""  # not the other server's address


def test_the_default_port_taken_means_a_free_one_said_on_stderr(recording):
    try:
        holder = _Holder(DEFAULT_WEB_PORT)
    except OSError:  # something here holds it already: the case under test all the same
        holder = None
    server = _view(str(recording), "--web")
    try:
        line = server.stdout.readline()
        chosen = int(re.match(r"open http://127\.0\.0\.1:(\d+)/\?url=", line).group(1))
        assert chosen != DEFAULT_WEB_PORT
    finally:
        server.send_signal(signal.SIGINT)
        _, err = server.communicate(timeout=30)
        if holder is not None:
            holder.close()
    assert f"twin: port {DEFAULT_WEB_PORT} is in use: serving the web viewer on port {chosen} instead" in err
    assert server.returncode == 130 and "Traceback" not in err
    time.sleep(1.0)
    with pytest.raises(OSError):  # Ctrl-C at once after the address stopped the viewer too
        socket.create_connection((LOOPBACK, chosen), timeout=1).close()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="without a display only Linux's viewer exits at once")
def test_the_native_viewer_listens_on_loopback_only(recording):
    """Rerun's native viewer, started as `twin view` starts it; with no display it stops at once,
    mostly after its gRPC server has said where it listens (a race: tried until it has)."""
    command = native_command(recording)
    assert command[command.index("--bind") + 1] == LOOPBACK
    heard = []
    for _ in range(12):
        done = subprocess.run(command, env=dict(HEADLESS, NO_COLOR="1", RUST_LOG="info"), capture_output=True,
                              text=True, timeout=60)
        said = re.sub(r"\x1b\[[0-9;]*m", "", done.stdout + done.stderr)
        heard += re.findall(r"Listening for gRPC connections on (\S+?):\d+", said)
        if heard:
            break
    assert heard and set(heard) == {LOOPBACK}, heard


# ---------------------------------------------------------------------------------- the browser


def _browser_or_skip():
    """Playwright's sync API if Chromium can be driven here; else a skip saying why, or under CI a
    failure (CI's set-up, scripts/test.sh, installs Chromium)."""
    reason = None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        reason = "playwright is not installed (pip install -e '.[test]')"
    if reason is None and not CHROMIUM.exists():
        reason = f"no Chromium at {CHROMIUM} (apt-get install chromium; scripts/test.sh does it as root)"
    if reason is not None:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the browser test: {reason}")
        pytest.skip(reason)
    return sync_playwright


def test_without_chromium_the_browser_test_skips_saying_why_but_fails_under_ci(monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "CHROMIUM", Path("/nonexistent/chromium"))
    for ci, outcome, message in ((None, pytest.skip.Exception, "no Chromium at /nonexistent/chromium"),
                                 ("true", pytest.fail.Exception, "CI must run the browser test: no Chromium at")):
        if ci is None:
            monkeypatch.delenv("CI", raising=False)
        else:
            monkeypatch.setenv("CI", ci)
        with pytest.raises(BaseException) as raised:  # a skip and a failure are both BaseExceptions
            _browser_or_skip()
        assert raised.type is outcome and message in str(raised.value), (ci, raised.type, raised.value)


def _share_like(image: np.ndarray, rgb, tolerance: float = 0.03) -> float:
    """The share of ``image``'s pixels of ``rgb``'s colour whatever their shading: their
    chromaticity (each channel over the three's sum) within ``tolerance`` of its."""
    pixels = image.reshape(-1, 3).astype(float)
    total = pixels.sum(axis=1)
    want = np.asarray(rgb, float) / sum(rgb)
    like = (np.abs(pixels / np.maximum(total, 1.0)[:, None] - want).max(axis=1) < tolerance) & (total > 90)
    return float(like.mean())


_NETWORK_ERRORS = ("Failed to load resource: net::ERR_", "TypeError: Failed to fetch")


def _viewer_copy(page, path: Path) -> set[str]:
    """The recording as the viewer holds it (the web viewer's own encoding of its store, through
    the handle its page keeps in ``window._handle``), written to ``path``; its entity paths, or
    none yet."""
    data = page.evaluate("""() => {
        let bytes;
        try { bytes = window._handle.save_recording(); } catch (e) { return ""; }
        let text = "";
        for (let i = 0; i < bytes.length; i += 32768) {
            text += String.fromCharCode.apply(null, bytes.subarray(i, i + 32768));
        }
        return btoa(text);
    }""")
    if not data:
        return set()
    path.write_bytes(base64.b64decode(data))
    try:
        return _entities(path)
    except ValueError:  # no recording in it yet (the viewer has made its store, no data has come)
        return set()


def test_the_web_viewer_in_chromium_shows_the_recording(tmp_path, recording):
    sync_playwright = _browser_or_skip()
    expected = _entities(recording)
    assert set(ENTITIES) <= expected
    port = free_port()
    server = _view(str(recording), "--web", "--port", str(port))
    console, responses, failed = [], [], []
    try:
        address = server.stdout.readline().split()[1]
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": 1200, "height": 750})
                page.on("console", lambda m: console.append((m.type, m.text)))
                page.on("response", lambda r: responses.append((r.status, r.url)))
                page.on("requestfailed", lambda r: failed.append(r.url))
                page.goto(address)
                deadline = time.monotonic() + VIEWER_LOAD_S
                page.wait_for_function("() => window._handle !== undefined", timeout=VIEWER_LOAD_S * 1000)
                shown: set[str] = set()
                while not expected <= shown and time.monotonic() < deadline:
                    time.sleep(3.0)
                    shown = _viewer_copy(page, tmp_path / "as_the_viewer_holds_it.rrd")
                time.sleep(2.0)  # a frame or two with everything drawn
                page.screenshot(path=str(tmp_path / "viewer.png"))
                assert page.title() == "Rerun Viewer"
                assert not page.evaluate("() => window._handle.has_panicked()")
            finally:
                browser.close()
    finally:
        server.send_signal(signal.SIGINT)
        server.communicate(timeout=30)
    time.sleep(1.0)
    with pytest.raises(OSError):  # the viewer stopped with `twin view`
        socket.create_connection((LOOPBACK, port), timeout=1).close()
    missing = sorted(expected - shown)
    assert not missing, f"the viewer lacks {len(missing)} of {len(expected)} entities, e.g. {missing[:5]}"
    local = [(status, url) for status, url in responses if url.startswith(f"http://{LOOPBACK}:")]
    assert any("MessageProxyService/ReadMessages" in url and status == 200 for status, url in local), local
    assert all(status == 200 for status, _ in local), local
    # offline, the page's calls to the internet (fonts, version check, telemetry) fail; nothing else may
    assert not [url for url in failed if url.startswith(f"http://{LOOPBACK}:")], failed
    errors = [text for kind, text in console if kind == "error" and not text.startswith(_NETWORK_ERRORS)]
    assert not errors, errors[:3]
    # what the screenshot shows: the 3-D view (left) draws the cardboard walls; the drive chip's
    # panel (top right) its command
    shot = np.asarray(Image.open(tmp_path / "viewer.png").convert("RGB"))
    height, width, _ = shot.shape
    walls = _share_like(shot[:, : width * 3 // 5], CARDBOARD.rgba[:3])
    assert walls > 0.01, f"the 3-D view shows {walls:.1%} cardboard"
    command = _share_like(shot[: height // 3, width * 3 // 5:], SIGNAL_COLOURS["command"])
    assert command > 0.0002, f"the drive chip's panel shows {command:.2%} of its command's colour"
    about_the_data = [text for kind, text in console if kind in ("error", "warning")
                      and re.search(r"recording|decod|chunk|\.rrd|store", text, re.IGNORECASE)]
    assert not about_the_data, about_the_data[:3]
