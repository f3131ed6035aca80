"""A simulated world for behaviour tests: character, scripted person and motion node over ROS 2.

:class:`SimWorld` starts three processes, each in its own process group:

* ``sim_node`` (the character's body: ``kinematic`` or ``mujoco``), placed at the part map's
  mount so its TF links agree with the motion node's targets;
* ``person_sim`` (a scripted person, ``demo`` or ``sweep``, or several people, ``people``),
  whose right wrists and heads a test can drag (:meth:`SimWorld.move_person`);
* ``motion_node`` running the behaviour under test, at ``rate_hz``;

and an :class:`~motion_graph.ros.observer.Observer` in the test process, which records the
behaviour's states and the newest ``/joint_states`` and TF frames. From those it answers
the questions behaviour tests ask: which states were entered
(:meth:`~SimWorld.wait_for_state`), where a body part is (forward kinematics of the
measured joints with the robot's URDF, placed like the motion node places it), how far it
is from a target output (``target/<name>`` on TF), from a person's part or from a point;
and what the motion node tells an agent: its bindings (:attr:`SimWorld.bindings`), the
events its states emit (:meth:`SimWorld.wait_for_emitted`), its ``/diagnostics``.

The processes inherit the environment: use it inside the ``ros_domain`` fixture (or set
``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` yourself) so parallel test
runs do not see each other. Every wait is bounded; :meth:`SimWorld.close` (also on ``with``
exit) stops every process (SIGINT, then SIGKILL) and is safe to call twice.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from motion_graph.errors import MotionGraphError
from motion_graph.geometry import FloatArray
from motion_graph.resources import behavior_file, character_part_map, character_urdf

MOTION_NODE = "/motion_graph"
PERSON_NODE = "/person_sim"
SIM_NODE = "/sim_node"
TARGET_PREFIX = "target/"
OVERRIDE_REPUBLISH_S = 0.1
"""Held person overrides are re-sent this often [s] (person_sim drops them after 3 s)."""



def _ros_arg(value: object) -> str:
    """A value as a ``-p name:=value`` argument (strings quoted, so ids stay text)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return "'" + value.replace("'", "") + "'"
    return repr(value)


class SimWorldError(MotionGraphError):
    """The simulated world did not come up, or a request to it failed."""


def _as_point(p: Sequence[float] | FloatArray) -> FloatArray:
    a = np.asarray(p, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise SimWorldError(f"a point needs 3 finite coordinates [m], got {p!r}")
    return a


class SimWorld:
    """The simulated character, a scripted person and a motion node (see the module docstring).

    Args:
        behavior: Behaviour file, or the name of a shipped one (``wave``, ``hand_match``).
        log_dir: Folder for the processes' output (``<node>.log``).
        body: ``kinematic`` (joints follow commands exactly; fast) or ``mujoco`` (physics).
        person: Person script: ``demo`` (walks up, offers a hand, leaves) or ``sweep``
            (stands 0.95 m away, right hand sweeping sideways).
        person_start_s: Script time the person starts at [s], once the world is ready.
        person_loop: Restart the person's script at its end (else hold the last pose).
        person_id: Id of the person in the REP-155 frame names (``r_wrist_<id>``).
        people: Several scripted people instead, ``["<id>:<script>", ...]`` (person_sim's
            ``people``, e.g. ``["1:left", "2:right"]``); ``person_id`` is then the first.
        motion_params: More parameters of the motion node at start-up (``chosen_person``,
            ``bind.<node>``, ...).
        person_sim: Start ``person_sim``; False: no scripted person (a test plays the
            tracker itself, e.g. with :meth:`~motion_graph.ros.observer.Observer.send_transform`).
        rate_hz: Control rate of the motion node [Hz].
        robot_tf: Also publish the character's link frames on TF (``sim_node``'s
            ``publish_tf``). Off by default: the motion node does not need them (it reads
            ``/joint_states``), they are the largest TF stream, and on a busy machine a
            lagging TF subscription makes people look stale to the motion node.
        params: Behaviour parameters to set once the motion node runs.
        urdf: Robot URDF (default: the package's character).
        part_map: Part map (default: the character's).
        startup_timeout_s: Longest wait for the nodes to come up [s].
        python: Interpreter for the node processes (default: this one).

    The world starts in the constructor; on failure every process is stopped and
    :class:`SimWorldError` says which node did not come up, with the end of its log. Until
    the motion node is active (and the observer hears its states), the person holds the
    script's last pose (``demo``: not there; ``sweep``: standing, arm down); then the script
    starts at ``person_start_s``, so every run tells the same story from the same point.
    """

    def __init__(
        self,
        behavior: str | Path,
        log_dir: str | Path,
        *,
        body: str = "kinematic",
        person: str = "demo",
        person_start_s: float = 0.0,
        person_loop: bool = True,
        person_id: str = "1",
        people: Sequence[str] = (),
        motion_params: Mapping[str, object] | None = None,
        person_sim: bool = True,
        rate_hz: float = 100.0,
        robot_tf: bool = False,
        params: Mapping[str, float] | None = None,
        urdf: str | Path | None = None,
        part_map: str | Path | None = None,
        startup_timeout_s: float = 60.0,
        python: str | None = None,
    ) -> None:
        # loaded when it runs: importing the module stays light
        from motion_graph.robot import load_robot, read_part_map_header
        from motion_graph.sim.person import SCRIPTS

        cast = [str(e).partition(":") for e in people] or [(person_id, ":", person)]
        for _, _, script in cast:
            if script not in SCRIPTS:
                raise SimWorldError(f"unknown person script {script!r}; valid: "
                                    f"{', '.join(SCRIPTS)}")
        person_id = cast[0][0]
        script_end_s = max(SCRIPTS[script](pid).end_s for pid, _, script in cast)

        self.behavior = str(behavior_file(str(behavior)))
        if not Path(self.behavior).is_file():
            raise SimWorldError(f"behaviour {behavior!r}: no such file {self.behavior}")
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.person_id = person_id
        self.urdf = Path(urdf) if urdf is not None else character_urdf()
        self.part_map_path = Path(part_map) if part_map is not None else character_part_map()
        self.robot, self.part_map = load_robot(self.urdf, self.part_map_path)
        _, mount_p, _ = read_part_map_header(self.part_map_path)
        self._python = python or sys.executable
        self._procs: dict[str, subprocess.Popen[bytes]] = {}
        self._held: dict[str, FloatArray] = {}
        self._held_lock = threading.Lock()
        self._stop = threading.Event()
        self._closed = False
        self.observer: Any = None
        self.t0_s = math.nan
        """When the person's script started (``time.monotonic()``) [s]."""
        self._hold_thread: threading.Thread | None = None
        base = "[" + ", ".join(repr(float(v)) for v in mount_p) + "]"
        try:
            self._spawn("sim_node", "-p", f"body:={body}", "-p", f"urdf:={self.urdf}",
                        "-p", f"part_map:={self.part_map_path}", "-p", f"base_position:={base}",
                        "-p", f"publish_tf:={'true' if robot_tf else 'false'}",
                        "-p", "autostart:=true")
            cast_args = (("-p", "people:=[" + ", ".join(repr(str(e)) for e in people) + "]")
                         if people else ())
            if person_sim:
                self._spawn("person_sim", "-p", f"script:={person}",  # parked at the end
                            "-p", f"start_s:={float(script_end_s)!r}", "-p", "loop:=false",
                            "-p", f"person_id:={person_id}", *cast_args)
            extra = [a for k, v in (motion_params or {}).items()
                     for a in ("-p", f"{k}:={_ros_arg(v)}")]
            self._spawn("motion_node", "-r", "__node:=motion_graph",
                        "-p", f"behavior:={self.behavior}", "-p", f"urdf:={self.urdf}",
                        "-p", f"part_map:={self.part_map_path}",
                        "-p", f"control_rate:={float(rate_hz)!r}", "-p", "autostart:=true",
                        *extra)
            # ROS is optional: loaded only for the ROS runs
            from motion_graph.ros.observer import Observer

            self.observer = Observer("motion_graph_test")
            self._wait_ready(startup_timeout_s)
            if params:
                self.set_params(**params)
            if person_sim:
                self.set_node_params(PERSON_NODE, {"loop": bool(person_loop),
                                                   "start_s": float(person_start_s)})
            self.t0_s = time.monotonic()
            self._hold_thread = threading.Thread(target=self._hold_loop, daemon=True,
                                                 name="sim_world_overrides")
            self._hold_thread.start()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ processes
    def _spawn(self, module: str, *ros_args: str) -> None:
        log = self.log_dir / f"{module}.log"
        env = dict(os.environ)
        env["PYTHONUNBUFFERED"] = "1"
        env["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"
        with log.open("wb") as fh:
            self._procs[module] = subprocess.Popen(
                [self._python, "-m", f"motion_graph.ros.{module}", "--ros-args", *ros_args],
                stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                start_new_session=True,
            )

    def _check_alive(self) -> None:
        for name, proc in self._procs.items():
            if proc.poll() is not None:
                raise SimWorldError(
                    f"{name} exited with code {proc.returncode}:\n{self.log_tail(name)}")

    def _wait_ready(self, timeout_s: float) -> None:
        obs = self.observer
        deadline = time.monotonic() + timeout_s
        checks = (
            ("sim_node", "no /joint_states", lambda: obs.joint_states_age_s() is not None),
            ("motion_node", "not active (no /motion_graph/state)", lambda: obs.state is not None),
        )
        for name, what, cond in checks:
            while not cond():
                self._check_alive()
                if time.monotonic() > deadline:
                    raise SimWorldError(
                        f"{name} did not come up in {timeout_s:g} s ({what}):\n"
                        f"{self.log_tail(name)}")
                time.sleep(0.05)

    def log_tail(self, node: str, lines: int = 30) -> str:
        """The end of a node's output (``sim_node``, ``person_sim`` or ``motion_node``)."""
        try:
            text = (self.log_dir / f"{node}.log").read_text(errors="replace").splitlines()
        except OSError:
            return "(no log)"
        return "\n".join(text[-lines:])

    def report(self) -> str:
        """States so far and the end of every node's log: a helpful assertion message."""
        states = " -> ".join(c.state for c in self.observer.states) if self.observer else ""
        logs = "\n".join(f"--- {n}\n{self.log_tail(n, 12)}" for n in self._procs)
        return f"states: {states or '(none)'}\n{logs}"

    def close(self) -> None:
        """Stop the processes and the observer (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._hold_thread is not None:
            self._hold_thread.join(1.0)
        if self.observer is not None:
            self.observer.close()
        for proc in self._procs.values():
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGINT)
        deadline = time.monotonic() + 5.0
        for proc in self._procs.values():
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(max(0.1, deadline - time.monotonic()))
        for proc in self._procs.values():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)  # whatever is left of the group
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(2.0)

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # ------------------------------------------------------------------ states
    @property
    def state(self) -> str | None:
        """The behaviour's current state (None before the motion node published one)."""
        return self.observer.state  # type: ignore[no-any-return]

    @property
    def states(self) -> list[str]:
        """Every state entered so far, in order."""
        return [c.state for c in self.observer.states]

    def wait_for_state(self, name: str, timeout_s: float) -> bool:
        """Wait until the behaviour has entered state ``name`` (now or earlier in the run).

        Returns:
            True when it did within ``timeout_s`` [s], else False.

        Raises:
            SimWorldError: A node process died while waiting.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            if name in self.states:
                return True
            self._check_alive()
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.02)

    # ------------------------------------------------------------------ geometry
    def joint_positions(self) -> FloatArray:
        """The newest measured joint positions [rad], in the robot's joint order.

        Raises:
            SimWorldError: A joint of the robot is missing from ``/joint_states``.
        """
        q = self.observer.joint_positions()
        missing = [n for n in self.robot.joint_names if n not in q]
        if missing:
            raise SimWorldError(f"/joint_states lacks {missing}")
        return np.array([q[n] for n in self.robot.joint_names])

    def part_position(self, part: str = "right_hand") -> FloatArray:
        """World position [m] of a body part, from the measured joints and the URDF."""
        frame = self.part_map.part(part).frame
        return np.asarray(self.robot.frame_pose(self.joint_positions(), frame)[0])

    def frame_position(self, frame: str, max_age_s: float | None = 1.0) -> FloatArray | None:
        """World position [m] of a TF frame, or None when unknown or older than ``max_age_s``."""
        pose = self.observer.lookup(frame, max_age_s=max_age_s)
        return None if pose is None else np.asarray(pose.p, dtype=float)

    def target_position(self, output: str) -> FloatArray | None:
        """World position [m] of the behaviour's output ``output`` (TF ``target/<output>``)."""
        return self.frame_position(TARGET_PREFIX + output)

    def person_position(self, part: str = "r_wrist",
                        person: str | None = None) -> FloatArray | None:
        """World position [m] of a part of a scripted person (``r_wrist``, ``head`` ...).

        Args:
            part: The REP-155 part.
            person: The person's id (default: the first person).
        """
        return self.frame_position(f"{part}_{person or self.person_id}")

    def part_distance(self, part: str, to: str | Sequence[float] | FloatArray) -> float:
        """Distance [m] from a body part to a point, a TF frame or ``target:<output>``.

        Args:
            part: Body part (``right_hand``).
            to: A world point [m]; a TF frame name (``r_wrist_1``); or ``target:<output>``
                for a behaviour output.

        Returns:
            The distance, or NaN while the frame is unknown.
        """
        if isinstance(to, str):
            p = (self.target_position(to.split(":", 1)[1]) if to.startswith("target:")
                 else self.frame_position(to))
            if p is None:
                return float("nan")
        else:
            p = _as_point(to)
        return float(np.linalg.norm(self.part_position(part) - p))

    def wait_for_distance(self, part: str, to: str | Sequence[float] | FloatArray,
                          below_m: float, timeout_s: float, *, hold_s: float = 0.0) -> float:
        """Wait until ``part_distance(part, to) < below_m`` (for ``hold_s`` in a row).

        Returns:
            The last distance measured [m] (below ``below_m`` on success; compare it, so the
            assertion message shows how close it got).

        Raises:
            SimWorldError: A node process died while waiting.
        """
        deadline = time.monotonic() + timeout_s
        since: float | None = None
        d = float("nan")
        best = float("inf")
        while True:
            d = self.part_distance(part, to)
            now = time.monotonic()
            if d < below_m:
                since = now if since is None else since
                if now - since >= hold_s:
                    return d
            else:
                since = None
            if np.isfinite(d):
                best = min(best, d)
            self._check_alive()
            if now >= deadline:
                return d if np.isfinite(d) else best
            time.sleep(0.02)

    # ------------------------------------------------------------------ acting
    def move_person(self, part: str, p: Sequence[float] | FloatArray, *,
                    hold: bool = True, person: str | None = None) -> None:
        """Drag a person part (``r_wrist`` or ``head``) to a world point [m].

        Args:
            part: ``r_wrist`` or ``head``.
            p: Where to [m], world frame.
            hold: Keep it there (re-sent every 0.1 s) until :meth:`release_person`; False
                sends it once (person_sim holds it for its ``override_timeout_s``).
            person: Whose part (an id of ``people``; default: the first person).
        """
        point = _as_point(p)
        if part not in ("r_wrist", "head"):
            raise SimWorldError(f"person_sim can move r_wrist or head, not {part!r}")
        if person is not None:
            part = f"{part}_{person}"
        if hold:
            with self._held_lock:
                self._held[part] = point
        self.observer.move_person(part, point, PERSON_NODE)

    def release_person(self, part: str | None = None, person: str | None = None) -> None:
        """Stop holding a dragged part (all when None); the script takes over after timeout."""
        with self._held_lock:
            if part is None:
                self._held.clear()
            else:
                self._held.pop(part if person is None else f"{part}_{person}", None)

    def _hold_loop(self) -> None:
        while not self._stop.wait(OVERRIDE_REPUBLISH_S):
            with self._held_lock:
                held = dict(self._held)
            for part, p in held.items():
                with contextlib.suppress(Exception):  # shutting down
                    self.observer.move_person(part, p, PERSON_NODE)

    def set_params(self, **values: float) -> None:
        """Set behaviour parameters (``params.<name>`` of the motion node).

        Raises:
            SimWorldError: The node refused one (out of range, unknown); says why.
        """
        self.set_node_params(MOTION_NODE, {f"params.{k}": float(v) for k, v in values.items()})

    def set_node_params(self, node: str, values: Mapping[str, object]) -> None:
        """Set parameters of any node (``/motion_graph``, ``/person_sim``, ``/sim_node``).

        Raises:
            SimWorldError: No answer, or the node refused one; says why.
        """
        # ROS is optional: loaded only for the ROS runs
        from motion_graph.ros.observer import ObserverError

        try:
            self.observer.set_parameters_or_raise(node, values)
        except ObserverError as exc:
            raise SimWorldError(str(exc)) from exc

    def send_event(self, name: str) -> None:
        """Post a named event (for the behaviour's ``event:`` transitions)."""
        self.observer.send_event(name)

    # ------------------------------------------------------------------ what an agent does
    def bind(self, node: str, source: str) -> None:
        """Re-bind the behaviour's input node ``node`` (``bind.<node>`` of the motion node).

        Raises:
            SimWorldError: Refused (unknown node, malformed source); says why.
        """
        self.set_node_params(MOTION_NODE, {f"bind.{node}": source})

    def choose_person(self, person: str) -> None:
        """The agent's chosen person (``chosen_person``; "" for nobody)."""
        self.set_node_params(MOTION_NODE, {"chosen_person": person})

    @property
    def bindings(self) -> dict[str, Any]:
        """The motion node's newest ``~/bindings`` (parsed JSON)."""
        return self.observer.bindings  # type: ignore[no-any-return]

    @property
    def emitted(self) -> list[str]:
        """Every event the behaviour's states emitted so far."""
        return self.observer.emitted  # type: ignore[no-any-return]

    def wait_for_emitted(self, name: str, timeout_s: float) -> bool:
        """Wait until a state emitted ``name``; True when it did within ``timeout_s`` [s]."""
        deadline = time.monotonic() + timeout_s
        while name not in self.emitted:
            self._check_alive()
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.02)
        return True

    def diagnostics(self) -> dict[str, str]:
        """The motion node's newest ``/diagnostics`` values (``<node>: motion engine``)."""
        return self.observer.diagnostics()  # type: ignore[no-any-return]
