"""The no-ROS preview: the behaviour being edited runs here, on the kinematic character.

With ``--no-ros`` there is no motion node to watch, so the editor runs one itself, with the
core alone: :class:`PreviewLink` is the :class:`~motion_graph.editor.live.RobotLink` of such a
server. A thread steps a :class:`~motion_graph.engine.MotionEngine` on the package's
character (:class:`~motion_graph.bodies.kinematic.KinematicBody`: ideal joints) at
:data:`RATE_HZ`, while a scripted person (:func:`~motion_graph.sim.person.demo_person`, looped)
walks up and offers a hand; the page's drags of the person's ``r_wrist`` or ``head`` hold for
:data:`OVERRIDE_S` after the last one, as ``person_sim``'s overrides do. What it computes goes
into the :class:`~motion_graph.editor.live.LiveHub` as the ROS side would put it there:
``robot_description`` (with the character's mount), ``joint_states``, the person's and the
targets' ``frames``, ``state``, ``params`` and a ``status`` saying this is a preview.

The behaviour previewed is the file the page opened (``show``) or saved (``reload``); a file
that does not load keeps the previous one running. This module is the only one of the
editor that uses the engine, the body and the simulated person.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np

from motion_graph.behavior import load_behavior
from motion_graph.bodies.kinematic import KinematicBody
from motion_graph.editor.live import LiveHub
from motion_graph.engine import MotionEngine
from motion_graph.errors import MotionGraphError
from motion_graph.geometry import Pose, matrix_to_quat_xyzw
from motion_graph.graph import StampedPose
from motion_graph.resources import character_part_map, character_urdf
from motion_graph.robot import load_robot
from motion_graph.sim.person import ScriptedPerson, demo_person

RATE_HZ = 50.0
"""Control rate of the preview [Hz]."""
OVERRIDE_S = 3.0
"""A dragged person part holds this long after its last ``move_person`` [s]."""
SOURCE = "preview"


def _frame(p: np.ndarray, R: np.ndarray) -> list[float]:
    return [*(float(v) for v in p), *(float(v) for v in matrix_to_quat_xyzw(np.asarray(R)))]


class PreviewLink:
    """Runs the previewed behaviour and answers the page's commands (see the module docstring).

    Args:
        hub: Where the live values go.
        person: The scripted person (default: the demo's, looped).
        character: Which of the package's characters (``hinge`` or ``ball``); a ball joint
            goes to the page as its URDF twin's hinges (the scalar convention), which is
            what the page's URDF loader shows.
    """

    def __init__(self, hub: LiveHub, person: ScriptedPerson | None = None,
                 character: str = "hinge") -> None:
        self.hub = hub
        urdf = character_urdf(character)
        self.robot, self.part_map = load_robot(urdf, character_part_map(character))
        self.person = person or demo_person()
        self.body = KinematicBody.for_robot(self.robot)
        self._lock = threading.Lock()
        self._engine: MotionEngine | None = None
        self._file: Path | None = None
        self._overrides: dict[str, tuple[np.ndarray, float]] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="editor-preview", daemon=True)
        mount = [*(float(v) for v in self.robot.base_position),
                 *(float(v) for v in matrix_to_quat_xyzw(np.asarray(self.robot.base_rotation)))]
        hub.set_robot_description(Path(urdf).read_text(encoding="utf-8"), mount)
        self._status("no behaviour opened yet")

    def _status(self, detail: str) -> None:
        self.hub.set_status(SOURCE, self._engine is not None,
                            f"no ROS: preview on the kinematic character; {detail}")

    # ------------------------------------------------------------------ lifetime
    def start(self) -> None:
        """Start the preview thread."""
        self._thread.start()

    def close(self) -> None:
        """Stop the preview thread."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)

    # ------------------------------------------------------------------ RobotLink
    def show(self, path: Path) -> tuple[bool, str]:
        """Preview ``path`` (unless it is the one running)."""
        if self._file is not None and Path(path).resolve() == self._file:
            return True, ""
        return self.reload(path)

    def reload(self, path: Path) -> tuple[bool, str]:
        """Load ``path`` and run it from the rest posture; keep the old one when it fails."""
        path = Path(path).resolve()
        try:
            spec = load_behavior(path, self.part_map.parts.keys())
            engine = MotionEngine(spec, self.robot, self.part_map)
        except (MotionGraphError, OSError) as exc:
            return False, f"the preview keeps its behaviour: {path.name}: {exc}"
        engine.reset(self.part_map.rest_q, 0.0)
        with self._lock:
            self._engine, self._file = engine, path
            self.body.reset(self.part_map.rest_q)
            self._t0 = time.monotonic()
        self._status(f"running {path.name}")
        self._publish_params(engine)
        return True, f"the preview (no ROS) now runs {path.name}"

    def set_param(self, name: str, value: float) -> tuple[bool, str]:
        """Set a behaviour parameter of the preview."""
        with self._lock:
            engine = self._engine
            if engine is None:
                return False, "no behaviour is previewed"
            try:
                engine.set_param(name, value)
            except MotionGraphError as exc:
                return False, str(exc)
        self._publish_params(engine)
        return True, ""

    def move_person(self, part: str, position: tuple[float, float, float]) -> tuple[bool, str]:
        """Hold the person's ``part`` at ``position`` (world [m]) for :data:`OVERRIDE_S`."""
        with self._lock:
            self._overrides[part] = (np.array(position, dtype=float), time.monotonic())
        return True, ""

    def post_event(self, name: str) -> tuple[bool, str]:
        """Post an event to the previewed state machine."""
        with self._lock:
            if self._engine is None:
                return False, "no behaviour is previewed"
            self._engine.post_event(name)
        return True, ""

    # ------------------------------------------------------------------ the loop
    def _publish_params(self, engine: MotionEngine) -> None:
        params = engine.behavior.parameters
        self.hub.set_params(dict(engine.params),
                            {n: (float(p.minimum), float(p.maximum)) for n, p in params.items()})

    def _person_parts(self, t_s: float, now: float) -> dict[str, Pose]:
        """The person at script time ``t_s``, with the page's drags applied."""
        parts = self.person.parts(t_s % self.person.end_s)
        for part, (p, since) in list(self._overrides.items()):
            if now - since > OVERRIDE_S:
                del self._overrides[part]
            elif part in parts:
                shift = p - parts[part].p
                parts[part] = Pose(p.copy(), parts[part].R)
                if part == "head" and "gaze" in parts:
                    parts["gaze"] = Pose(parts["gaze"].p + shift, parts["gaze"].R)
        return parts

    def _loop(self) -> None:
        dt = 1.0 / RATE_HZ
        publish_every = max(1, round(RATE_HZ / 30.0))
        next_t = time.monotonic()
        i = 0
        while not self._stop.is_set():
            next_t += dt
            with self._lock:
                if self._engine is not None:
                    self._step(self._engine, dt, publish=i % publish_every == 0)
            i += 1
            self._stop.wait(max(0.0, next_t - time.monotonic()))
            if time.monotonic() - next_t > 1.0:  # fell far behind (a busy machine): go on
                next_t = time.monotonic()

    def _step(self, engine: MotionEngine, dt: float, *, publish: bool) -> None:
        now = time.monotonic()
        t = now - self._t0
        parts = self._person_parts(t, now)
        pid = self.person.person_id
        engine.inputs.people = (
            {pid: {k: StampedPose(pose, t) for k, pose in parts.items()}} if parts else {})
        before = engine.state
        q, dq = engine.tick(t, dt)
        self.body.send(q, dq)
        self.body.advance(dt)
        if engine.state != before or publish:
            self.hub.set_state(engine.state)
        if not publish:
            return
        reading = self.body.read()
        layout = self.robot.layout
        self.hub.set_joint_states(layout.scalar_names, layout.to_scalar(reading.q)[0].tolist())
        frames = {f"{part}_{pid}": _frame(pose.p, pose.R) for part, pose in parts.items()}
        for node in engine.behavior.graph.nodes:
            if node.type == "output":
                value = engine.graph.value(node.name)
                if value.valid:
                    frames[f"target/{node.name}"] = _frame(
                        np.array(value.pt), np.array(value.Rt).reshape(3, 3))
        self.hub.set_frames(frames)
