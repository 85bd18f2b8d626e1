"""The meshcat server gough_pin starts: loopback only by default, and it dies with its parent.

meshcat 0.3.2's own launcher binds its web server on every interface (0.0.0.0) while it
prints a loopback URL, and survives a ``kill -9`` of the program that started it (it runs in a
session of its own).  This module is the same server (:class:`ZMQWebSocketBridge`) run as
``python -m gough_pin.viewer.meshcat_server --host H --port P --parent PID``:

* the web server and the ZeroMQ socket listen on ``--host`` only (default 127.0.0.1);
* on Linux the kernel sends it SIGTERM when its parent dies (``PR_SET_PDEATHSIG``), and a
  watchdog thread also exits when the parent process is gone (any POSIX system);
* it prints ``zmq_url=...`` and ``web_url=...`` like meshcat's, and nothing else;
* an IPv6 address (``::1``, ``::``) is bracketed in both URLs and the ZeroMQ sockets get
  ``IPV6`` on (:func:`enable_ipv6`, also on the client side); a host name is refused (the
  ZeroMQ socket binds addresses only).

:func:`start_server` launches it and returns the process and its URLs.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

#: How often the watchdog looks at the parent [s].
WATCHDOG_PERIOD_S = 0.5
_PR_SET_PDEATHSIG = 1


@dataclass
class ServerProcess:
    """A running server: the process, its ZeroMQ and web URLs."""

    process: subprocess.Popen
    zmq_url: str
    web_url: str


def is_ipv6(host: str) -> bool:
    """Whether ``host`` is an IPv6 address (``::1``, ``::``, ``[::1]``)."""
    import ipaddress

    try:
        return ipaddress.ip_address(host.strip("[]")).version == 6
    except ValueError:
        return False


def check_host(host: str) -> str:
    """The address to listen on without brackets, or a :class:`ValueError` naming ``--host``
    when it is not an IP address (``localhost`` is taken as 127.0.0.1)."""
    import ipaddress

    bare = host.strip().strip("[]")
    if bare == "localhost":
        return "127.0.0.1"
    try:
        ipaddress.ip_address(bare)
    except ValueError:
        raise ValueError(f"--host {host!r}: give an IP address to listen on (127.0.0.1, ::1, "
                         "0.0.0.0, ::, or an interface's address), not a host name") from None
    return bare


def enable_ipv6(context: object) -> None:
    """New sockets of this ZeroMQ ``context`` accept IPv6 endpoints (``tcp://[::1]:6000``)."""
    import zmq

    context.setsockopt(zmq.IPV6, 1)  # type: ignore[attr-defined]


def start_server(host: str = "127.0.0.1", port: int = 7000, timeout_s: float = 30.0
                 ) -> ServerProcess:
    """Start the server as a child process and wait for its URLs."""
    host = check_host(host)
    command = [sys.executable, "-u", "-m", "gough_pin.viewer.meshcat_server", "--host", host,
               "--port", str(port), "--parent", str(os.getpid())]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                               text=True, start_new_session=True)
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout_s
    assert process.stdout is not None
    while len(urls) < 2:
        line = process.stdout.readline()
        if not line:
            if process.poll() is not None or time.monotonic() > deadline:
                process.kill()
                raise RuntimeError(f"the meshcat server did not start (exit {process.poll()})")
            continue
        key, _, value = line.strip().partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    return ServerProcess(process, urls["zmq_url"], urls["web_url"])


def _die_with_parent(parent: int) -> None:
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        except (OSError, AttributeError):  # no prctl: the watchdog alone
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(0)

    def watch() -> None:
        while True:
            time.sleep(WATCHDOG_PERIOD_S)
            if os.getppid() != parent:
                os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=7000)
    parser.add_argument("--parent", type=int, required=True)
    args = parser.parse_args()
    _die_with_parent(args.parent)
    signal.signal(signal.SIGTERM, lambda *_: os._exit(0))

    import tornado.web
    from meshcat.servers import zmqserver

    listen = tornado.web.Application.listen

    def listen_on_host(self, port, address="", **kwargs):  # noqa: ANN001, ANN202
        return listen(self, port, address=args.host, **kwargs)

    tornado.web.Application.listen = listen_on_host
    sys.stderr = open(os.devnull, "w")  # meshcat's "Port in use, trying another" chatter
    zmqserver.DEFAULT_FILESERVER_PORT = args.port
    url_host = args.host
    if is_ipv6(args.host):  # tornado takes the bare address, the URLs want brackets
        enable_ipv6(zmqserver.ZMQWebSocketBridge.context)
        url_host = f"[{args.host}]"
    bridge = zmqserver.ZMQWebSocketBridge(host=url_host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    bridge.run()


if __name__ == "__main__":
    main()
