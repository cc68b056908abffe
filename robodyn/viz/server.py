"""A Meshcat server that listens on 127.0.0.1 only (``python -m robodyn.viz.server``), and
:func:`start_server` / :func:`stop_server`, which run it for a viewer.

meshcat-python's own server binds its web port on every interface although it prints
127.0.0.1 (tornado's ``listen`` defaults to all addresses). This one is meshcat's
``ZMQWebSocketBridge`` with its web application bound to loopback; the ZeroMQ socket already
binds 127.0.0.1. It prints ``zmq_url=...`` and ``web_url=...`` on its first two lines, as
meshcat's server does, or ``error: ...`` on stderr and exits with code 3 when a port is busy.
Given ``--parent PID`` it exits within 0.2 s of that process ending, however it ends (a
thread watches its parent's pid).
"""

from __future__ import annotations

import argparse
import atexit
import os
import select
import subprocess
import sys
import threading
import time
from typing import Any

from robodyn.errors import RobodynError
from robodyn.viz.scene import SERVER_TIMEOUT

LOOPBACK = "127.0.0.1"
EXIT_PORT_BUSY = 3


def _bridge_class() -> type:
    import tornado.web
    from meshcat.servers import zmqserver

    class LoopbackApplication(tornado.web.Application):
        def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:
            return super().listen(port, address=LOOPBACK, **kwargs)  # whatever was asked

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):  # type: ignore[misc]
        def make_app(self) -> tornado.web.Application:
            static = {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}
            return LoopbackApplication(
                [
                    (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache, static),
                    (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
                ]
            )

    return LoopbackBridge


def _die_with(parent: int) -> None:
    """Exit when process ``parent`` ends (its pid is no longer this process's parent)."""
    # (Linux's PR_SET_PDEATHSIG would fire when the *thread* that started the server ends,
    # which kills the server of a viewer made in a worker thread: watch the pid instead.)
    if os.getppid() != parent:  # the parent ended already
        os._exit(0)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.2)
        os._exit(0)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=None, help="web port (default: from 7000)")
    parser.add_argument("--zmq-port", type=int, default=None, help="ZeroMQ port (from 6000)")
    parser.add_argument("--parent", type=int, default=None, help="exit when this process ends")
    args = parser.parse_args(argv)
    if args.parent is not None:
        _die_with(args.parent)
    import zmq

    bridge_class = _bridge_class()
    zmq_url = None if args.zmq_port is None else f"tcp://{LOOPBACK}:{args.zmq_port}"
    try:
        bridge = bridge_class(zmq_url=zmq_url, host=LOOPBACK, port=args.port)
    except OSError as err:  # an explicit --port that is taken
        print(f"error: web port {args.port} is busy ({err.strerror})", file=sys.stderr)
        return EXIT_PORT_BUSY
    except zmq.error.ZMQError as err:  # an explicit --zmq-port that is taken
        print(f"error: ZeroMQ port {args.zmq_port} is busy ({err})", file=sys.stderr)
        return EXIT_PORT_BUSY
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


def start_server(port: int | None) -> tuple[subprocess.Popen[bytes], str, str]:
    """Start robodyn's loopback Meshcat server; returns (process, zmq_url, web_url).

    The server watches this process and exits when it ends, however it ends (SIGTERM,
    SIGKILL, a crash); it also stops at this interpreter's exit.

    Raises:
        RobodynError: a bad port, or the server did not start.
    """
    args = [sys.executable, "-u", "-m", "robodyn.viz.server", "--parent", str(os.getpid())]
    if port is not None:
        if isinstance(port, bool) or not (isinstance(port, int) and 0 < port < 65536):
            raise RobodynError(f"port must be an integer in 1..65535, got {port!r}")
        args += ["--port", str(port)]
    # unbuffered pipes: select() must see every line the server writes
    process = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, bufsize=0
    )
    lines: list[str] = []
    deadline = time.monotonic() + SERVER_TIMEOUT
    if process.stdout is None or process.stderr is None:  # pragma: no cover - PIPE given
        raise RobodynError("the Meshcat server's output could not be read")
    while len(lines) < 2:
        remaining = deadline - time.monotonic()
        ready, _, _ = select.select([process.stdout], [], [], max(remaining, 0))
        line = process.stdout.readline().decode("utf-8").strip() if ready else ""
        if line:
            lines.append(line)
        elif process.poll() is not None or remaining <= 0:
            if process.poll() is None:
                process.kill()
            process.wait()
            error = process.stderr.read().decode("utf-8", errors="replace").strip()
            stop_server(process)
            message = error.splitlines()[-1] if error else "it did not start in time"
            raise RobodynError(
                f"the Meshcat server did not start: {message.removeprefix('error: ')}"
            )
    zmq_url, web_url = (line.split("=", 1)[1] for line in lines)
    atexit.register(stop_server, process)
    return process, zmq_url, web_url


def stop_server(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        process.kill()
    process.wait()
    for stream in (process.stdout, process.stderr):
        if stream is not None:
            stream.close()


if __name__ == "__main__":
    sys.exit(main())
