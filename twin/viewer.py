"""`twin view`: a recording in Rerun's viewer, natively where there is a display, else in the web
viewer that the bundled Rerun serves on this machine's loopback address (no display needed:
open the printed address in a browser here, or through an SSH tunnel). Both listen on loopback
only. The file is read before anything starts (a damaged or foreign file is a one-line error,
not a viewer waiting for ever), and a web port another program holds is refused (named) or
passed over (the default)."""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
import warnings
from pathlib import Path

from rerun.chunk import RrdReader

LOOPBACK = "127.0.0.1"
DEFAULT_WEB_PORT = 9090  # Rerun's own default
START_TIMEOUT_S = 30.0
RRD_MAGIC = b"RRF"  # an .rrd file begins with RRF and its format's digit (RRF2 for Rerun 0.41)


class ViewerError(RuntimeError):
    """The viewer cannot be started (the message says why, in one line)."""


def rerun_executable() -> str:
    return shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


def has_display() -> bool:
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_recording(path: Path) -> Path:
    """``path`` if it is a Rerun recording that Rerun's own reader can open, else ValueError
    saying why (the viewer would otherwise wait for ever on a file it cannot decode)."""
    if path.suffix != ".rrd":
        raise ValueError(f"a Rerun recording ends in .rrd, got {str(path)!r}")
    if not path.is_file():
        raise ValueError(f"no recording at {path}")
    with path.open("rb") as f:
        head = f.read(len(RRD_MAGIC) + 1)
    if not head:
        raise ValueError(f"{path} is empty, not a Rerun recording")
    if not head.startswith(RRD_MAGIC):
        raise ValueError(f"{path} is not a Rerun recording (an .rrd file begins with {RRD_MAGIC.decode()}, "
                         f"this one with {head!r})")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a file without Rerun's footer is read whole, and that is fine
            recordings = RrdReader(path).recordings()
    except RuntimeError as error:
        reason = str(error).split(f"{path}: ", 1)[-1]
        raise ValueError(f"{path} is a damaged Rerun recording: {reason}") from None
    if not recordings:
        raise ValueError(f"{path} holds no recording (only a blueprint)")
    return path


def free_port() -> int:
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def port_is_free(port: int) -> bool:
    """Whether a server could listen on ``port`` on loopback now (one listening on any address
    holds it; a closed connection's TIME_WAIT does not)."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((LOOPBACK, port))
        except OSError:
            return False
    return True


def choose_web_port(port: int | None) -> int:
    """The port asked for, refused (ValueError) if another program holds it; with none asked
    for, DEFAULT_WEB_PORT or, if that is taken, a free one (said on stderr)."""
    if port is not None:
        if not port_is_free(port):
            raise ValueError(f"port {port} on {LOOPBACK} is in use by another program: name a free one with --port")
        return port
    if port_is_free(DEFAULT_WEB_PORT):
        return DEFAULT_WEB_PORT
    chosen = free_port()
    print(f"twin: port {DEFAULT_WEB_PORT} is in use: serving the web viewer on port {chosen} instead", file=sys.stderr)
    return chosen


def native_command(path: Path) -> list[str]:
    """Rerun's native viewer on ``path``: its gRPC server on loopback only, on 9876 or, if another
    program holds that, a free port (so the recording never goes to whatever listens there)."""
    return [rerun_executable(), "--bind", LOOPBACK, "--port", "auto", str(path)]


def web_address(web_port: int, grpc_port: int) -> str:
    """The page that opens the recording served on the gRPC port."""
    return f"http://{LOOPBACK}:{web_port}/?url=rerun%2Bhttp%3A%2F%2F{LOOPBACK}%3A{grpc_port}%2Fproxy"


def _last_line(log) -> str:
    """The viewer's last message, without its terminal colours."""
    log.seek(0)
    lines = re.sub(r"\x1b\[[0-9;]*m", "", log.read().decode(errors="replace")).strip().splitlines()
    return lines[-1] if lines else "no message"


def serve_web(path: Path, web_port: int, log) -> tuple[subprocess.Popen, str]:
    """Start Rerun's web viewer for ``path`` on loopback (its messages into the binary file
    ``log``: a pipe nobody reads would stall it); return the server and the address, once the
    page answers."""
    grpc_port = free_port()
    # its own process group: the `rerun` command is a launcher that starts the viewer's binary, and
    # stopping the viewer must stop both (stop_server)
    server = subprocess.Popen([rerun_executable(), "--serve-web", "--bind", LOOPBACK, "--web-viewer-port",
                               str(web_port), "--port", str(grpc_port), str(path)],
                              stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if server.poll() is not None:
                raise ViewerError(f"Rerun's web viewer did not start on port {web_port}: {_last_line(log)}")
            try:
                with urllib.request.urlopen(f"http://{LOOPBACK}:{web_port}/", timeout=1.0) as page:
                    if page.status == 200 and server.poll() is None:  # the page is ours: our server lives
                        return server, web_address(web_port, grpc_port)
            except OSError:
                time.sleep(0.2)
        raise ViewerError(f"Rerun's web viewer did not answer on port {web_port} within {START_TIMEOUT_S:.0f} s")
    except BaseException:  # a failure, or Ctrl-C while it starts: the server goes too
        stop_server(server)
        raise


def view(path: Path, web: bool = False, web_port: int | None = None) -> int:
    """Show the recording; with ``web`` (or without a display) serve it until interrupted, on
    ``web_port`` (None: :func:`choose_web_port`'s)."""
    check_recording(path)
    if not web and has_display():
        return subprocess.call(native_command(path))
    if not web:
        print("twin: no display here: serving the recording in Rerun's web viewer instead", file=sys.stderr)
    port = choose_web_port(web_port)
    with tempfile.TemporaryFile() as log:
        server, address = serve_web(path, port, log)
        try:  # from here on, however the command ends, the server stops with it
            print(f"open {address} in a browser (Ctrl-C stops the viewer)", flush=True)
            code = server.wait()
        finally:
            stop_server(server)
        if code > 0:
            raise ViewerError(f"Rerun's web viewer stopped (exit code {code}): {_last_line(log)}")
    return code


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
