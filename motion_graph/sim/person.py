"""A scripted person: REP-155 body parts as a function of time, for demos and tests.

The person is described by keyframes of where they stand, which way they face and where
their right wrist is; everything else (head, shoulders, left wrist) follows from a simple
body model. Between keyframes positions are interpolated linearly, so a keyframe pair
describes a constant-velocity motion, which the hand-matching tests rely on.

All positions are in the world frame [m] (REP-103: x forward from the character, z up).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from motion_graph.errors import MotionGraphError
from motion_graph.geometry import Pose, yaw_matrix

BODY_HEIGHT_M = 1.10
"""Height of the ``body`` frame (chest) above the floor [m]."""
HEAD_HEIGHT_M = 1.62
"""Height of the ``head`` frame above the floor [m]."""
SHOULDER_HEIGHT_M = 1.40
SHOULDER_HALF_WIDTH_M = 0.19
HANGING_WRIST_HEIGHT_M = 0.80


@dataclass(frozen=True)
class PersonKeyframe:
    """Where the person is at time ``t_s``.

    Attributes:
        t_s: Time [s].
        xy: Standing position on the floor [m], world frame.
        yaw: Heading [rad]; pi faces the character at the origin from +x.
        r_wrist: Right wrist position [m] in the world frame, or None to let it hang.
        present: False while the person is not seen by the tracker.
    """

    t_s: float
    xy: tuple[float, float]
    yaw: float = math.pi
    r_wrist: tuple[float, float, float] | None = None
    present: bool = True


class ScriptedPerson:
    """A person that moves through keyframes.

    Args:
        keyframes: At least one keyframe, in increasing time.
        person_id: Id used in REP-155 frame names (``head_<id>``).

    Raises:
        MotionGraphError: Keyframes empty or not in increasing time.
    """

    def __init__(self, keyframes: Sequence[PersonKeyframe], person_id: str = "1") -> None:
        if not keyframes:
            raise MotionGraphError("a scripted person needs at least one keyframe")
        times = [k.t_s for k in keyframes]
        for i, (a, b) in enumerate(itertools.pairwise(times)):
            if b <= a:
                raise MotionGraphError(
                    f"keyframe times must increase strictly: keyframe {i + 1} is at {b} s, "
                    f"not after keyframe {i} at {a} s"
                )
        self.keyframes = tuple(keyframes)
        self.person_id = person_id
        self._times = np.array(times)

    def _segment(self, t_s: float) -> tuple[PersonKeyframe, PersonKeyframe, float]:
        i = int(np.searchsorted(self._times, t_s, side="right")) - 1
        if i < 0:
            k = self.keyframes[0]
            return k, k, 0.0
        if i >= len(self.keyframes) - 1:
            k = self.keyframes[-1]
            return k, k, 0.0
        a, b = self.keyframes[i], self.keyframes[i + 1]
        return a, b, (t_s - a.t_s) / (b.t_s - a.t_s)

    def present(self, t_s: float) -> bool:
        """Whether the tracker sees the person at ``t_s`` (the earlier keyframe decides)."""
        a, _, _ = self._segment(t_s)
        return a.present if t_s >= self.keyframes[0].t_s else False

    def parts(self, t_s: float) -> dict[str, Pose]:
        """Return the visible body parts at ``t_s`` as world poses (empty when not present)."""
        if not self.present(t_s):
            return {}
        a, b, s = self._segment(t_s)
        x = a.xy[0] + s * (b.xy[0] - a.xy[0])
        y = a.xy[1] + s * (b.xy[1] - a.xy[1])
        yaw = a.yaw + s * (b.yaw - a.yaw)
        R = yaw_matrix(yaw)
        fwd = R[:, 0]
        left = R[:, 1]
        base = np.array([x, y, 0.0])
        out: dict[str, Pose] = {
            "body": Pose(base + np.array([0.0, 0.0, BODY_HEIGHT_M]), R.copy()),
            "head": Pose(base + np.array([0.0, 0.0, HEAD_HEIGHT_M]), R.copy()),
            "gaze": Pose(base + np.array([0.0, 0.0, HEAD_HEIGHT_M]) + 0.1 * fwd, R.copy()),
        }
        r_sh = base + np.array([0.0, 0.0, SHOULDER_HEIGHT_M]) - SHOULDER_HALF_WIDTH_M * left
        l_sh = base + np.array([0.0, 0.0, SHOULDER_HEIGHT_M]) + SHOULDER_HALF_WIDTH_M * left
        out["r_shoulder"] = Pose(r_sh, R.copy())
        out["l_shoulder"] = Pose(l_sh, R.copy())
        wa = self._wrist(a)
        r_wr = wa + s * (self._wrist(b) - wa)
        out["r_wrist"] = Pose(r_wr, R.copy())
        out["r_elbow"] = Pose(0.5 * (r_sh + r_wr) - 0.05 * fwd, R.copy())
        l_wr = l_sh + self._hang(fwd)
        out["l_wrist"] = Pose(l_wr, R.copy())
        out["l_elbow"] = Pose(0.5 * (l_sh + l_wr), R.copy())
        return out

    @staticmethod
    def _hang(fwd: np.ndarray) -> np.ndarray:
        return np.array([0.0, 0.0, HANGING_WRIST_HEIGHT_M - SHOULDER_HEIGHT_M]) + 0.05 * fwd

    def _wrist(self, k: PersonKeyframe) -> np.ndarray:
        """The right wrist of keyframe ``k``: given, or hanging beside the body."""
        if k.r_wrist is not None:
            return np.array(k.r_wrist, dtype=float)
        R = yaw_matrix(k.yaw)
        r_sh = np.array([k.xy[0], k.xy[1], SHOULDER_HEIGHT_M]) - SHOULDER_HALF_WIDTH_M * R[:, 1]
        return np.asarray(r_sh + self._hang(R[:, 0]))

    def velocity(self, part: str, t_s: float, dt_s: float = 1e-3) -> np.ndarray:
        """Finite-difference velocity [m/s] of a part at ``t_s`` (zeros when not visible)."""
        p0 = self.parts(t_s - dt_s).get(part)
        p1 = self.parts(t_s + dt_s).get(part)
        if p0 is None or p1 is None:
            return np.zeros(3)
        return np.asarray((p1.p - p0.p) / (2.0 * dt_s))

    @property
    def end_s(self) -> float:
        """Time of the last keyframe [s]."""
        return self.keyframes[-1].t_s


def demo_person(person_id: str = "1") -> ScriptedPerson:
    """The demo's person: walks up, steps sideways, offers a hand and moves it, then leaves.

    Timeline [s]: 1 appears 3 m away; 1-4 walks up to 0.95 m; 6-9 steps 0.4 m to the
    character's left and back; 10 raises the right wrist in front of the character; 11-17
    sweeps it sideways at 0.3 m/s; 18 drops it; 20-23 walks away; 23 leaves.
    """
    wr_a = (0.42, -0.30, 1.25)
    wr_b = (0.42, 0.06, 1.25)
    sweep_s = abs(wr_b[1] - wr_a[1]) / 0.3
    k = [
        PersonKeyframe(0.0, (3.0, 0.0), present=False),
        PersonKeyframe(1.0, (3.0, 0.0)),
        PersonKeyframe(4.0, (0.95, 0.0)),
        PersonKeyframe(6.0, (0.95, 0.0)),
        PersonKeyframe(7.5, (0.95, 0.4), yaw=math.pi - 0.35),
        PersonKeyframe(9.0, (0.95, 0.0)),
        PersonKeyframe(10.0, (0.95, 0.0), r_wrist=wr_a),
        PersonKeyframe(11.0, (0.95, 0.0), r_wrist=wr_a),
        PersonKeyframe(11.0 + sweep_s, (0.95, 0.0), r_wrist=wr_b),
        PersonKeyframe(11.0 + 2 * sweep_s, (0.95, 0.0), r_wrist=wr_a),
        PersonKeyframe(11.0 + 3 * sweep_s, (0.95, 0.0), r_wrist=wr_b),
        PersonKeyframe(18.0, (0.95, 0.0)),
        PersonKeyframe(20.0, (0.95, 0.0)),
        PersonKeyframe(23.0, (3.0, 0.0)),
        PersonKeyframe(23.5, (3.0, 0.0), present=False),
    ]
    return ScriptedPerson(k, person_id)


def sweeping_hand(
    speed_mps: float = 0.3,
    start_s: float = 2.0,
    sweeps: int = 4,
    a: tuple[float, float, float] = (0.42, -0.32, 1.22),
    b: tuple[float, float, float] = (0.42, 0.04, 1.22),
    person_id: str = "1",
) -> ScriptedPerson:
    """A person standing 0.95 m away whose right wrist sweeps between ``a`` and ``b``.

    The wrist is held still at ``a`` from ``start_s`` for 1 s, then moves at ``speed_mps``
    [m/s] back and forth ``sweeps`` times, then the arm drops.
    """
    length = float(np.linalg.norm(np.subtract(b, a)))
    seg_s = length / speed_mps
    k = [
        PersonKeyframe(0.0, (0.95, 0.0)),
        PersonKeyframe(start_s, (0.95, 0.0), r_wrist=a),
        PersonKeyframe(start_s + 1.0, (0.95, 0.0), r_wrist=a),
    ]
    t = start_s + 1.0
    for i in range(sweeps):
        t += seg_s
        k.append(PersonKeyframe(t, (0.95, 0.0), r_wrist=b if i % 2 == 0 else a))
    k.append(PersonKeyframe(t + 1.0, (0.95, 0.0)))
    return ScriptedPerson(k, person_id)


def _facing(x: float, y: float) -> float:
    """The heading [rad] of someone at (x, y) who faces the character at the origin."""
    return math.atan2(-y, -x)


def visitor(side: float, person_id: str, *, appear_s: float, offer_s: float,
            offer_for_s: float = 10.0, end_s: float = 32.0) -> ScriptedPerson:
    """One of two people who walk up to the character and, later, offer a hand.

    The person appears 3 m away at ``appear_s``, walks up in 3.5 s to stand 0.9 m in front
    of the character and ``side`` [m] to its left (negative: to its right), facing it; at
    ``offer_s`` they hold their right wrist out in front of the character's right shoulder
    (within its reach) for ``offer_for_s``, then drop it; they leave at ``end_s - 3``.

    Args:
        side: Where they stand across the character [m] (+y: its left).
        person_id: The REP-155 id.
        appear_s: When the tracker first sees them [s].
        offer_s: When they offer their hand [s].
        offer_for_s: How long they hold it out [s].
        end_s: The script's end (they are gone) [s].
    """
    start = (3.0, 3.0 * side)
    stand = (0.9, side)
    yaw = _facing(*stand)
    wrist = (0.42, -0.22 + 0.25 * side, 1.12)  # in front of the character's right shoulder
    leave = end_s - 3.0
    k = [
        PersonKeyframe(0.0, start, yaw=_facing(*start), present=False),
        PersonKeyframe(appear_s, start, yaw=_facing(*start)),
        PersonKeyframe(appear_s + 3.5, stand, yaw=yaw),
        PersonKeyframe(offer_s - 0.8, stand, yaw=yaw),
        PersonKeyframe(offer_s, stand, yaw=yaw, r_wrist=wrist),
        PersonKeyframe(offer_s + offer_for_s, stand, yaw=yaw, r_wrist=wrist),
        PersonKeyframe(offer_s + offer_for_s + 0.8, stand, yaw=yaw),
        PersonKeyframe(leave, stand, yaw=yaw),
        PersonKeyframe(end_s - 0.5, start, yaw=_facing(*start)),
        PersonKeyframe(end_s, start, present=False),
    ]
    return ScriptedPerson(k, person_id)


def left_visitor(person_id: str = "1") -> ScriptedPerson:
    """The two-person scenario's first person: on the character's left, offers a hand at 16 s.

    Arrives at 0.5-4 s, 0.45 m to the character's left (see :func:`visitor`).
    """
    return visitor(0.45, person_id, appear_s=0.5, offer_s=16.0)


def right_visitor(person_id: str = "2") -> ScriptedPerson:
    """The two-person scenario's second person: on the character's right, offers at 8 s.

    Arrives at 1.5-5 s, 0.45 m to the character's right (see :func:`visitor`).
    """
    return visitor(-0.45, person_id, appear_s=1.5, offer_s=8.0)


SCRIPTS: dict[str, Callable[[str], ScriptedPerson]] = {
    "demo": demo_person,
    "sweep": lambda person_id: sweeping_hand(person_id=person_id),
    "left": left_visitor,
    "right": right_visitor,
}
"""The scripted people by name: each ``f(person_id) -> ScriptedPerson``."""
