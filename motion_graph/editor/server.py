"""The behaviour editor's web server: options, start-up checks, logging and uvicorn.

Serves the built frontend and the API of ``docs/editor.md`` with uvicorn on
``127.0.0.1:8765`` by default. What the page's live view talks to is a
:class:`~motion_graph.editor.live.RobotLink` handed in by the caller: the ``editor``
executable (:mod:`motion_graph.ros.editor_main`) attaches the ROS node there, and without
ROS (``--no-ros``, or ``python -m motion_graph.editor.server``) the server runs the
behaviour itself on the kinematic character (:mod:`motion_graph.editor.preview`). This
module imports no ROS.

Binding to anything but a loopback address needs a token (``--token`` or the environment
variable ``MOTION_GRAPH_EDITOR_TOKEN``); with a token, every request must carry it. The
token never appears in the server's output (:class:`~motion_graph.editor.guard.RedactFilter`
on every log handler).
"""

from __future__ import annotations

import argparse
import contextlib
import ipaddress
import logging
import os
import re
import signal
import socket
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path

from motion_graph.editor.app import EditorConfig
from motion_graph.editor.guard import LOG, LOOPBACK_HOSTS, RedactFilter, session_value
from motion_graph.editor.live import LiveHub, RobotLink
from motion_graph.editor.live_socket import MAX_WS_MESSAGE_BYTES
from motion_graph.resources import CHARACTERS

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
TOKEN_ENV = "MOTION_GRAPH_EDITOR_TOKEN"
STATIC_DIR = Path(__file__).with_name("static")
"""Where ``npm run build`` in ``editor/`` puts the frontend."""
MIN_TOKEN_LENGTH = 8
_TOKEN = re.compile(r"^[A-Za-z0-9._~-]+$")
EXIT_USAGE = 2


class StartupError(Exception):
    """The server refuses to start with these options (the message says why)."""


class _StopError(BaseException):
    """SIGINT/SIGTERM: uvicorn shut down gracefully and re-raised the signal; stop now."""


def _stop(signum: int, frame: object) -> None:
    raise _StopError(signum)


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this machine's loopback only."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def served_hosts(host: str) -> frozenset[str] | None:
    """Host names a ``Host`` header may give for a server listening on ``host``.

    None (any) off loopback. On ``127.0.0.1``, ``localhost`` or ``::1``: those three names;
    on another loopback address (``127.0.0.2``): that address, the only name that reaches it.
    """
    if not is_loopback(host):
        return None
    name = host.strip("[]").lower()
    if name in LOOPBACK_HOSTS:
        return LOOPBACK_HOSTS
    return frozenset({str(ipaddress.ip_address(name))})


def check_token(token: str) -> None:
    """Refuse a token that is too short or would need escaping in a URL or a cookie.

    Raises:
        StartupError: The token is not usable.
    """
    if len(token) < MIN_TOKEN_LENGTH:
        raise StartupError(f"the token must be at least {MIN_TOKEN_LENGTH} characters")
    if not _TOKEN.match(token):
        raise StartupError("the token may hold letters, digits and . _ ~ - only")


@dataclass(frozen=True)
class Settings:
    """The resolved command-line options."""

    host: str
    port: int
    token: str | None
    config: EditorConfig
    use_ros: bool
    log_level: str
    character: str = "hinge"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``editor``."""
    p = argparse.ArgumentParser(
        prog="editor", description="Behaviour editor: web server and ROS node.")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help="address to listen on (default 127.0.0.1); anything but loopback "
                   "needs --token")
    p.add_argument("--port", type=int, default=DEFAULT_PORT,
                   help=f"TCP port (default {DEFAULT_PORT}; 0: any free one, printed)")
    p.add_argument("--token", default=None,
                   help=f"require this bearer token on every request (default: ${TOKEN_ENV})")
    p.add_argument("--behaviors-dir", default=None,
                   help="folder of behaviour files to edit (default: the package's "
                   "config/behaviors)")
    p.add_argument("--static-dir", default=None,
                   help="built frontend (default: motion_graph/editor/static)")
    p.add_argument("--part-map", default=None,
                   help="part map whose body parts behaviours may use (default: the "
                   "character's)")
    p.add_argument("--character", choices=CHARACTERS, default="hinge",
                   help="the package's character the preview (--no-ros) runs on and whose "
                   "part map is the default: hinge or ball")
    p.add_argument("--no-ros", action="store_true",
                   help="no ROS node: the live view previews the behaviour on the kinematic "
                   "character, run by the editor itself")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="also accept WebSockets and changes from pages of this origin, e.g. "
                   "the frontend's dev server http://localhost:5173 (repeatable)")
    p.add_argument("--log-level", default="info",
                   choices=("critical", "error", "warning", "info", "debug"))
    return p


def resolve_settings(args: argparse.Namespace, environ: dict[str, str]) -> Settings:
    """Check the options and fill in the defaults.

    Raises:
        StartupError: A non-loopback host without a token, a bad token, port or folder.
    """
    from motion_graph.resources import character_part_map, resource
    from motion_graph.robot import read_part_names

    token = args.token if args.token is not None else environ.get(TOKEN_ENV) or None
    if token is not None:
        check_token(token)
    loopback = is_loopback(args.host)
    if not loopback and token is None:
        raise StartupError(
            f"refusing to listen on {args.host!r} without a token: anyone who can reach it "
            f"could change behaviours and move the robot. Give --token TOKEN (or set "
            f"{TOKEN_ENV}), or listen on 127.0.0.1")
    if not 0 <= args.port <= 65535:
        raise StartupError(f"--port must be in [0, 65535], got {args.port}")
    folder = Path(args.behaviors_dir) if args.behaviors_dir else resource("config", "behaviors")
    if not folder.is_dir():
        raise StartupError(f"behaviours folder {folder} does not exist")
    part_map = args.part_map or character_part_map(args.character)
    config = EditorConfig(
        behaviors_dir=folder,
        static_dir=Path(args.static_dir) if args.static_dir else STATIC_DIR,
        body_parts=tuple(read_part_names(part_map)),
        token=token,
        allowed_hosts=served_hosts(args.host),
        allowed_origins=tuple(args.allow_origin),
    )
    return Settings(args.host, args.port, token, config, not args.no_ros, args.log_level,
                    args.character)


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """``[ours..., "--ros-args", ros...]`` -> ``(ours, ros)``."""
    items = list(argv)
    if "--ros-args" not in items:
        return items, []
    i = items.index("--ros-args")
    return items[:i], items[i + 1:]


def redact_logs(token: str | None) -> RedactFilter:
    """Put a :class:`RedactFilter` on every handler that prints (uvicorn's and ours)."""
    flt = RedactFilter([token, session_value(token)] if token else [])
    if not LOG.handlers:
        ours = logging.StreamHandler(sys.stderr)
        ours.setFormatter(logging.Formatter("%(message)s"))
        LOG.addHandler(ours)
        LOG.setLevel(logging.INFO)
        LOG.propagate = False
    names = ("", "uvicorn", "uvicorn.error", "uvicorn.access", "motion_graph.editor",
             "websockets", "websockets.server")
    for name in names:
        for handler in logging.getLogger(name).handlers:
            if flt not in handler.filters:
                handler.addFilter(flt)
    return flt


def serve(settings: Settings, hub: LiveHub, link: RobotLink) -> None:
    """Run the web server until SIGINT/SIGTERM."""
    import uvicorn

    from motion_graph.editor.app import create_app

    app = create_app(settings.config, hub, link)
    config = uvicorn.Config(
        app, host=settings.host, port=settings.port, log_level=settings.log_level,
        lifespan="off", proxy_headers=False, ws_max_size=MAX_WS_MESSAGE_BYTES,
        timeout_graceful_shutdown=2, access_log=settings.log_level == "debug",
    )
    redact_logs(settings.token)  # after uvicorn.Config, which sets up its handlers
    token_note = " (token required)" if settings.token else ""

    class _Server(uvicorn.Server):
        async def startup(self, sockets: list[socket.socket] | None = None) -> None:
            await super().startup(sockets)
            for server in getattr(self, "servers", []):
                for sock in server.sockets:
                    host, port = sock.getsockname()[:2]
                    shown = f"[{host}]" if ":" in host else host
                    print(f"editor: serving http://{shown}:{port}/{token_note}", flush=True)

    _Server(config).run()


@contextlib.contextmanager
def preview_link(settings: Settings, hub: LiveHub, ros_args: list[str]) -> Iterator[RobotLink]:
    """The no-ROS link: the behaviour runs here, on the kinematic character."""
    from motion_graph.editor.preview import PreviewLink

    link = PreviewLink(hub, character=settings.character)
    link.start()
    try:
        yield link
    finally:
        link.close()


LinkFactory = Callable[[Settings, LiveHub, list[str]], AbstractContextManager[RobotLink]]
"""Makes the live view's link for the settings, the hub and the ROS arguments."""


def main(argv: Sequence[str] | None = None, attach_ros: LinkFactory | None = None) -> int:
    """Run the editor until SIGINT/SIGTERM.

    Args:
        argv: Command-line arguments (default: ``sys.argv[1:]``).
        attach_ros: Makes the ROS link (given by :mod:`motion_graph.ros.editor_main`); None:
            no ROS, as with ``--no-ros``.

    Returns:
        0 after a normal stop; 2 when the options are refused.
    """
    ours, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(ours)
    try:
        settings = resolve_settings(args, dict(os.environ))
    except StartupError as e:
        print(f"editor: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    hub = LiveHub()
    # uvicorn handles SIGINT/SIGTERM while serving, then raises the signal again: end here.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop)
    factory = attach_ros if settings.use_ros and attach_ros is not None else preview_link
    with contextlib.suppress(_StopError), factory(settings, hub, ros_args) as link:
        try:
            serve(settings, hub, link)
        except _StopError:
            pass
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):  # cleaning up is bounded: finish it
                signal.signal(sig, signal.SIG_IGN)
    return 0


if __name__ == "__main__":
    sys.exit(main())
