"""A Meshcat server that listens on 127.0.0.1 only (run as ``python -m robodyn.meshcat_server``).

meshcat-python's own server binds its web port on every interface although it prints
127.0.0.1 (tornado's ``listen`` defaults to all addresses). This one is meshcat's
``ZMQWebSocketBridge`` with its web application bound to loopback; the ZeroMQ socket already
binds 127.0.0.1. It prints ``zmq_url=...`` and ``web_url=...`` on its first two lines, as
meshcat's server does, or ``error: ...`` on stderr and exits with code 3 when a port is busy.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

LOOPBACK = "127.0.0.1"
EXIT_PORT_BUSY = 3


def _bridge_class() -> type:
    import tornado.web
    from meshcat.servers import zmqserver

    class LoopbackApplication(tornado.web.Application):
        def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:
            return super().listen(port, address=LOOPBACK, **kwargs)  # whatever was asked

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self) -> tornado.web.Application:
            static = {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}
            return LoopbackApplication(
                [
                    (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache, static),
                    (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
                ]
            )

    return LoopbackBridge


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=None, help="web port (default: from 7000)")
    parser.add_argument("--zmq-port", type=int, default=None, help="ZeroMQ port (from 6000)")
    args = parser.parse_args(argv)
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


if __name__ == "__main__":
    sys.exit(main())
