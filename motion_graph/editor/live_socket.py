"""``WS /api/live``: live values out, commands in, with bounded queues (``docs/editor.md``).

What a client sends is checked as it arrives (:func:`parse_command`) and queued per
connection in a :class:`CommandQueue`, which one worker task per connection empties:

* ``set_param`` is coalesced per parameter (only the latest value matters), ``move_person``
  per part, ``preview`` to the latest file; events queue in order, at most
  :data:`MAX_PENDING_EVENTS`; at most :data:`MAX_PENDING` commands wait in all;
* a client sending more than :data:`RATE_PER_S` messages a second (over a burst of
  :data:`BURST`) is abusive: its connection is closed (code 1008) and it is logged;
* the commands reach the robot through their own few threads (:data:`COMMAND_THREADS`), so a
  slow robot or a flood never holds up the file API;
* at most :data:`MAX_CONNECTIONS` sockets are open at once (more are closed, code 1013).

The server side reads a socket only as fast as it handles it, so a client that sends faster
is held back by TCP itself, and what is kept per connection stays bounded.
"""

from __future__ import annotations

import json
import logging
import math
import re
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import anyio
import anyio.to_thread
from starlette.websockets import WebSocket, WebSocketDisconnect

from motion_graph.behavior.schema import NAME_PATTERN
from motion_graph.editor.live import LIVE_RATE_HZ, PERSON_PARTS_MOVABLE, LiveHub, RobotLink

MAX_WS_MESSAGE_BYTES = 64 * 1024
"""Largest accepted WebSocket message from a client [bytes]."""
RATE_PER_S = 200.0
"""Messages a second a client may send on average; a page sends some 20-60 while dragging."""
BURST = 400
"""Messages a client may send at once above :data:`RATE_PER_S`."""
MAX_PENDING = 128
"""Most commands waiting per connection."""
MAX_PENDING_EVENTS = 32
"""Most events waiting per connection."""
MAX_CONNECTIONS = 16
"""Most live sockets open at once."""
COMMAND_THREADS = 4
"""Threads that carry commands to the robot (shared by every connection)."""
EVENT_MAX_CHARS = 200
_NAME = re.compile(NAME_PATTERN)
LOG = logging.getLogger("motion_graph.editor")


@dataclass(frozen=True)
class Command:
    """One checked client command.

    Attributes:
        kind: ``set_param``, ``move_person``, ``event`` or ``preview``.
        key: What later commands of the same kind replace (the parameter, the part), or a
            unique key for events.
        args: The arguments for the robot link.
    """

    kind: str
    key: str
    args: tuple[Any, ...]


class CommandRefusedError(Exception):
    """A client message that is not a valid command; ``reply`` is what to answer."""

    def __init__(self, reply: dict[str, Any]) -> None:
        super().__init__(reply.get("message") or reply.get("reason"))
        self.reply = reply


def _finite(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _error(message: str) -> CommandRefusedError:
    return CommandRefusedError({"type": "error", "message": message})


def parse_command(text: str, serial: int) -> Command:
    """Check one client message.

    Raises:
        CommandRefusedError: With the reply that says what is wrong.
    """
    try:
        msg = json.loads(text)
    except ValueError as e:
        raise _error(f"not JSON: {e}") from None
    except RecursionError:
        raise _error("not JSON: nested too deeply") from None
    kind = msg.get("type") if isinstance(msg, dict) else None
    if kind == "set_param":
        name, value = msg.get("name"), msg.get("value")
        if not isinstance(name, str) or not _NAME.match(name):
            raise CommandRefusedError({"type": "param_result", "name": name, "ok": False,
                                  "reason": "name must be a parameter name"})
        if not _finite(value):
            raise CommandRefusedError({"type": "param_result", "name": name, "ok": False,
                                  "reason": f"value must be a finite number, got {value!r}"})
        return Command("set_param", name, (name, float(value)))
    if kind == "move_person":
        part, position = msg.get("part"), msg.get("position")
        if part not in PERSON_PARTS_MOVABLE:
            raise _error(f"move_person: part must be one of {', '.join(PERSON_PARTS_MOVABLE)}, "
                         f"got {part!r}")
        if (not isinstance(position, list) or len(position) != 3
                or not all(_finite(x) for x in position)):
            raise _error("move_person: position must be [x, y, z] (finite numbers, world "
                         "frame, metres)")
        x, y, z = (float(v) for v in position)
        return Command("move_person", str(part), (str(part), (x, y, z)))
    if kind == "event":
        name = msg.get("name")
        if not isinstance(name, str) or not name.strip() or len(name) > EVENT_MAX_CHARS:
            raise _error("event: name must be a non-empty string")
        return Command("event", f"#{serial}", (name.strip(),))
    if kind == "preview":
        file = msg.get("file")
        if not isinstance(file, str) or len(file) > 255:
            raise _error("preview: file must be a behaviour file name")
        return Command("preview", "", (file,))
    raise _error(f"unknown message type {kind!r}; expected set_param, move_person, event or "
                 "preview")


class CommandQueue:
    """The commands of one connection waiting for the robot (bounded, coalescing)."""

    def __init__(self) -> None:
        self._items: OrderedDict[tuple[str, str], Command] = OrderedDict()
        self._events = 0
        self._ready = anyio.Event()

    def __len__(self) -> int:
        return len(self._items)

    def put(self, command: Command) -> str | None:
        """Queue ``command`` (replacing a waiting one of its kind and key); why not, or None."""
        key = (command.kind, command.key)
        if key in self._items:
            self._items[key] = command  # coalesced: only the latest matters
        else:
            if command.kind == "event" and self._events >= MAX_PENDING_EVENTS:
                return f"more than {MAX_PENDING_EVENTS} events waiting; this one is dropped"
            if len(self._items) >= MAX_PENDING:
                return f"more than {MAX_PENDING} commands waiting; this one is dropped"
            self._items[key] = command
            self._events += command.kind == "event"
        self._ready.set()
        return None

    async def get(self) -> Command:
        """The oldest waiting command (waits for one)."""
        while not self._items:
            self._ready = anyio.Event()
            await self._ready.wait()
        _, command = self._items.popitem(last=False)
        self._events -= command.kind == "event"
        return command


class RateLimit:
    """A token bucket: :data:`RATE_PER_S` a second, :data:`BURST` at once."""

    def __init__(self, rate_per_s: float = RATE_PER_S, burst: int = BURST) -> None:
        self.rate, self.burst = rate_per_s, float(burst)
        self.tokens = float(burst)
        self.t = time.monotonic()

    def take(self) -> bool:
        """Whether one more message is within the limit."""
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.t) * self.rate)
        self.t = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True


class LiveEndpoint:
    """The ``/api/live`` handler, shared by every connection.

    Args:
        hub: Live values to push.
        link: Where commands go.
        preview_path: Turns a file name of a ``preview`` command into its checked path
            (raises ``ValueError`` with the reason when refused).
    """

    def __init__(self, hub: LiveHub, link: RobotLink,
                 preview_path: Callable[[str], Any]) -> None:
        self.hub = hub
        self.link = link
        self.preview_path = preview_path
        self.connections = 0
        self.threads = anyio.CapacityLimiter(COMMAND_THREADS)

    async def run_command(self, command: Command) -> dict[str, Any] | None:
        """Carry out one command; the reply to send, if any."""
        link = self.link
        if command.kind == "set_param":
            name, value = command.args
            ok, reason = await anyio.to_thread.run_sync(link.set_param, name, value,
                                                        limiter=self.threads)
            return {"type": "param_result", "name": name, "ok": ok, "reason": reason}
        if command.kind == "move_person":
            part, xyz = command.args
            ok, reason = await anyio.to_thread.run_sync(link.move_person, part, xyz,
                                                        limiter=self.threads)
            return None if ok else {"type": "error", "message": f"move_person: {reason}"}
        if command.kind == "event":
            ok, reason = await anyio.to_thread.run_sync(link.post_event, command.args[0],
                                                        limiter=self.threads)
            return None if ok else {"type": "error", "message": f"event: {reason}"}
        try:
            path = self.preview_path(command.args[0])
        except ValueError as e:
            return {"type": "error", "message": f"preview: {e}"}
        ok, reason = await anyio.to_thread.run_sync(link.show, path, limiter=self.threads)
        return None if ok else {"type": "error", "message": f"preview: {reason}"}

    async def handle(self, ws: WebSocket) -> None:
        """Serve one connection until it closes."""
        if self.connections >= MAX_CONNECTIONS:
            await ws.close(code=1013, reason=f"more than {MAX_CONNECTIONS} live connections")
            return
        self.connections += 1
        try:
            await ws.accept()
            await self._serve(ws)
        finally:
            self.connections -= 1

    async def _serve(self, ws: WebSocket) -> None:
        send_lock = anyio.Lock()
        gone = anyio.Event()
        queue = CommandQueue()
        limit = RateLimit()

        async def send(message: dict[str, Any]) -> None:
            try:
                async with send_lock:
                    await ws.send_text(json.dumps(message, allow_nan=False))
            except (WebSocketDisconnect, RuntimeError, OSError):
                gone.set()  # closed under us; the receive loop ends too

        async def push() -> None:
            seen: dict[str, int] = {}
            while not gone.is_set():
                for message in self.hub.changes(seen):
                    await send(message)
                await anyio.sleep(1.0 / LIVE_RATE_HZ)

        async def work() -> None:
            while not gone.is_set():
                reply = await self.run_command(await queue.get())
                if reply is not None:
                    await send(reply)

        async with anyio.create_task_group() as tg:
            tg.start_soon(push)
            tg.start_soon(work)
            serial = 0
            try:
                while not gone.is_set():
                    message = await ws.receive()
                    if message["type"] == "websocket.disconnect":
                        break
                    if not limit.take():
                        client = ws.client.host if ws.client else "?"
                        LOG.warning("editor: closed the live socket of %s: more than %d "
                                    "messages a second", client, int(RATE_PER_S))
                        await ws.close(code=1008, reason=f"more than {int(RATE_PER_S)} "
                                       "messages a second")
                        break
                    text = message.get("text")
                    serial += 1
                    if not isinstance(text, str):
                        await send({"type": "error", "message": "send JSON text messages"})
                        continue
                    if len(text) > MAX_WS_MESSAGE_BYTES:
                        await send({"type": "error", "message": "message too large"})
                        continue
                    try:
                        command = parse_command(text, serial)
                    except CommandRefusedError as e:
                        await send(e.reply)
                        continue
                    why = queue.put(command)
                    if why is not None:
                        await send({"type": "error", "message": why})
                    # Let the worker take it: buffered messages are received without a
                    # pause, and a fast sender would otherwise starve the commands.
                    await anyio.sleep(0)
            except (WebSocketDisconnect, RuntimeError, OSError):
                pass  # the client went away (or the server is closing)
            finally:
                gone.set()
                tg.cancel_scope.cancel()
