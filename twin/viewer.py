"""`twin view`: a recording in Rerun's viewer, natively where there is a display, else in the web
viewer that the bundled Rerun serves on this machine's loopback address (no display needed:
open the printed address in a browser here, or through an SSH tunnel)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

LOOPBACK = "127.0.0.1"
DEFAULT_WEB_PORT = 9090  # Rerun's own default
START_TIMEOUT_S = 30.0


class ViewerError(RuntimeError):
    """The viewer cannot be started (the message says why, in one line)."""


def rerun_executable() -> str:
    return shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


def has_display() -> bool:
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_recording(path: Path) -> Path:
    if path.suffix != ".rrd":
        raise ValueError(f"a Rerun recording ends in .rrd, got {str(path)!r}")
    if not path.is_file():
        raise ValueError(f"no recording at {path}")
    return path


def free_port() -> int:
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def web_address(web_port: int, grpc_port: int) -> str:
    """The page that opens the recording served on the gRPC port."""
    return f"http://{LOOPBACK}:{web_port}/?url=rerun%2Bhttp%3A%2F%2F{LOOPBACK}%3A{grpc_port}%2Fproxy"


def serve_web(path: Path, web_port: int = DEFAULT_WEB_PORT) -> tuple[subprocess.Popen, str]:
    """Start Rerun's web viewer for ``path`` on loopback; return the server and the address,
    once the page answers."""
    grpc_port = free_port()
    # its own process group: the `rerun` command is a launcher that starts the viewer's binary, and
    # stopping the viewer must stop both (stop_server)
    server = subprocess.Popen([rerun_executable(), "--serve-web", "--bind", LOOPBACK, "--web-viewer-port",
                               str(web_port), "--port", str(grpc_port), str(path)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if server.poll() is not None:
            reason = (server.stderr.read() or "").strip().splitlines()
            raise ViewerError(f"Rerun's web viewer did not start on port {web_port}: "
                              f"{reason[-1] if reason else 'exit code ' + str(server.returncode)}")
        try:
            with urllib.request.urlopen(f"http://{LOOPBACK}:{web_port}/", timeout=1.0) as page:
                if page.status == 200:
                    return server, web_address(web_port, grpc_port)
        except OSError:
            time.sleep(0.2)
    stop_server(server)
    raise ViewerError(f"Rerun's web viewer did not answer on port {web_port} within {START_TIMEOUT_S:.0f} s")


def view(path: Path, web: bool = False, web_port: int = DEFAULT_WEB_PORT) -> int:
    """Show the recording; with ``web`` (or without a display) serve it until interrupted."""
    check_recording(path)
    if not web and has_display():
        return subprocess.call([rerun_executable(), str(path)])
    if not web:
        print("twin: no display here: serving the recording in Rerun's web viewer instead", file=sys.stderr)
    server, address = serve_web(path, web_port)
    print(f"open {address} in a browser (Ctrl-C stops the viewer)", flush=True)
    try:
        return server.wait()
    finally:
        stop_server(server)


def stop_server(server: subprocess.Popen) -> None:
    """Stop the viewer's whole process group (the launcher and the binary it started)."""
    for sig, wait_s in ((signal.SIGTERM, 10.0), (signal.SIGKILL, 10.0)):
        try:
            os.killpg(server.pid, sig)
        except ProcessLookupError:  # the group is gone
            break
        try:
            server.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            continue
        try:  # the launcher has gone; its binary too?
            os.killpg(server.pid, 0)
        except ProcessLookupError:
            break
