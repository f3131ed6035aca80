"""The driver's state of each servo: hot values in arrays for the cycle, the rest per servo.

:class:`ChainState` holds, in joint order, what every cycle reads and writes as numpy arrays
(measured position and speed, their times, the last goal written and when, the hold target,
and the freshness, read and online flags) plus the per-joint constants of the conversions
and limits, so a cycle converts, checks and rate limits all servos in a few vector
operations. :class:`ServoState` is one servo's view: the slow state (firmware, torque,
errors, status readings, messages) as attributes, and properties onto its slot of the
arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from motion_graph.bodies.dynamixel.config import JointServo
from motion_graph.bodies.dynamixel.safety import shape_goals
from motion_graph.geometry import FloatArray

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: A reading implies an impossible speed above this many times the model's factory
#: Velocity Limit (44), which is about its no-load speed at the recommended voltage.
PHYSICAL_SPEED_MARGIN = 1.5
#: Timing slack of the implied-speed check: when a servo sampled its position within the
#: cycle is not known to better than this [s].
SPEED_CHECK_SLACK_S = 0.005
#: Position slack of the implied-speed check [ticks] (encoder noise and rounding).
SPEED_CHECK_SLACK_TICKS = 2.0


def physical_max_speed_rad_s(joint: JointServo) -> float:
    """Largest speed the servo of ``joint`` can really turn at [rad/s] (with margin)."""
    info = joint.info
    return PHYSICAL_SPEED_MARGIN * info.defaults["velocity_limit"] * info.rad_s_per_velocity_unit


class ChainState:
    """Per-servo values of the whole chain as arrays, in joint order (see the module doc).

    Args:
        joints: The joint servos, in joint order.
    """

    def __init__(self, joints: tuple[JointServo, ...]) -> None:
        n = len(joints)
        self.n = n
        # measured
        self.q: FloatArray = np.zeros(n)
        self.dq: FloatArray = np.zeros(n)
        self.t_read: FloatArray = np.full(n, -math.inf)  # on the body's clock [s]
        self.t_mono: FloatArray = np.full(n, -math.inf)  # time.monotonic, for the speed check
        self.fresh: BoolArray = np.zeros(n, dtype=bool)  # read in the current call
        self.read_ok: BoolArray = np.zeros(n, dtype=bool)
        self.online: BoolArray = np.zeros(n, dtype=bool)
        # commanded
        self.goal: FloatArray = np.full(n, math.nan)  # last goal the servo took [rad]
        self.t_goal: FloatArray = np.full(n, -math.inf)  # when [s, body clock]
        self.hold: FloatArray = np.full(n, math.nan)  # where a hold is walking it to [rad]
        # constants
        self.zero: FloatArray = np.array([j.zero_offset_ticks for j in joints], dtype=float)
        self.k: FloatArray = np.array([j.direction * j.info.ticks_per_rad for j in joints])
        self.v: FloatArray = np.array(
            [j.direction * j.info.rad_s_per_velocity_unit for j in joints]
        )
        self.tick_lo: IntArray = np.array([j.tick_limits[0] for j in joints], dtype=np.int64)
        self.tick_hi: IntArray = np.array([j.tick_limits[1] for j in joints], dtype=np.int64)
        self.lower: FloatArray = np.array([j.min_rad for j in joints], dtype=float)
        self.upper: FloatArray = np.array([j.max_rad for j in joints], dtype=float)
        self.vmax: FloatArray = np.array([j.max_velocity_rad_s for j in joints], dtype=float)
        self.vphys: FloatArray = np.array([physical_max_speed_rad_s(j) for j in joints])
        self.slack_rad: FloatArray = SPEED_CHECK_SLACK_TICKS / np.abs(self.k)

    def ticks(self, idx: IntArray, q: FloatArray) -> IntArray:
        """Goal Position of servos ``idx`` for joint angles ``q``, inside the limits [ticks]."""
        raw = np.rint(self.zero[idx] + self.k[idx] * q).astype(np.int64)
        return np.minimum(self.tick_hi[idx], np.maximum(self.tick_lo[idx], raw))

    def decode(self, idx: IntArray, data: NDArray[np.uint8]) -> tuple[FloatArray, FloatArray]:
        """Joint angles [rad] and speeds [rad/s] from Present Velocity + Position bytes."""
        raw = np.ascontiguousarray(data, dtype=np.uint8).view("<i4")  # (m, 2): velocity, pos
        q = (raw[:, 1] - self.zero[idx]) / self.k[idx]
        dq = raw[:, 0] * self.v[idx]
        return q, dq

    def implausible(
        self, idx: IntArray, q: FloatArray, dq: FloatArray, mono: float
    ) -> BoolArray:
        """Readings that imply a speed above the servos' physical maximum.

        Either the reported speed, or the move since the last good reading over the time
        between them (plus :data:`SPEED_CHECK_SLACK_S` and :data:`SPEED_CHECK_SLACK_TICKS`).
        """
        vphys = self.vphys[idx]
        dt = mono - self.t_mono[idx] + SPEED_CHECK_SLACK_S
        moved = np.abs(q - self.q[idx])  # dt is +inf before the first reading: no jump
        out: BoolArray = (moved > vphys * dt + self.slack_rad[idx]) | (np.abs(dq) > vphys)
        return out

    def step_toward(
        self, idx: IntArray, desired: FloatArray, now: float, max_step_dt_s: float
    ) -> FloatArray:
        """Goals for servos ``idx`` moved from their last goal toward ``desired``.

        Each moves by at most ``max_velocity_rad_s * min(now - t_goal, max_step_dt_s)``;
        ``desired`` is clamped into the joint limits first.
        """
        return shape_goals(
            desired, self.goal[idx], self.lower[idx], self.upper[idx], self.vmax[idx],
            now - self.t_goal[idx], max_step_dt_s,
        )

    def limited(self, i: int, q: float) -> float:
        """``q`` clamped into joint ``i``'s limits [rad]."""
        return min(float(self.upper[i]), max(float(self.lower[i]), q))


class ServoState:
    """One servo: slow state as attributes, cycle state through its slot of :class:`ChainState`.

    Args:
        joint: The joint servo.
        index: Its joint index.
        chain: The chain's arrays.
    """

    def __init__(self, joint: JointServo, index: int, chain: ChainState) -> None:
        self.joint = joint
        self.index = index
        self.id = joint.id
        self._c = chain
        self.firmware: int | None = None
        self.torque: bool | None = None
        self.hw_error = 0
        self.need_hw_read = False
        self.temperature_c: float | None = None
        self.voltage_v: float | None = None
        self.effort: float | None = None
        self.reconnects = 0
        self.message = ""
        self.suspect_reads = 0
        self.watchdog_firings = 0
        self.watchdog_unreported = False  # fired, not yet in a diagnostics() snapshot
        self.watchdog_reported_until = -math.inf  # [s, time.monotonic]

    # ------------------------------------------------------------------ cycle state
    @property
    def online(self) -> bool:
        """Answering (not given up on)."""
        return bool(self._c.online[self.index])

    @online.setter
    def online(self, value: bool) -> None:
        self._c.online[self.index] = value

    @property
    def read_ok(self) -> bool:
        """The last read of its position succeeded."""
        return bool(self._c.read_ok[self.index])

    @read_ok.setter
    def read_ok(self, value: bool) -> None:
        self._c.read_ok[self.index] = value

    @property
    def fresh(self) -> bool:
        """Its position was read in the current call."""
        return bool(self._c.fresh[self.index])

    @property
    def q(self) -> float:
        """Last good joint angle [rad]."""
        return float(self._c.q[self.index])

    @property
    def dq(self) -> float:
        """Last good joint speed [rad/s]."""
        return float(self._c.dq[self.index])

    @property
    def t_read(self) -> float:
        """When it was read [s, body clock]."""
        return float(self._c.t_read[self.index])

    @property
    def goal(self) -> float | None:
        """The last goal it took [rad] (None before the first)."""
        g = float(self._c.goal[self.index])
        return None if math.isnan(g) else g

    def measured(self, q: float, dq: float, now: float, mono: float) -> None:
        """Take a reading that succeeded (in the current call)."""
        i, c = self.index, self._c
        c.q[i], c.dq[i], c.t_read[i], c.t_mono[i] = q, dq, now, mono
        c.read_ok[i] = c.fresh[i] = True

    def took_goal(self, q: float, now: float) -> None:
        """The servo accepted goal ``q`` [rad] at ``now`` (body clock)."""
        self._c.goal[self.index] = q
        self._c.t_goal[self.index] = now

    def lost(self) -> None:
        """Offline: not answering (its last readings stay, marked stale)."""
        i, c = self.index, self._c
        c.online[i] = c.read_ok[i] = c.fresh[i] = False

    # ------------------------------------------------------------------ conversions
    def tick(self, q: float) -> int:
        """Goal Position for joint angle ``q`` [rad], inside the limits (= JointServo.goal_tick)."""
        i, c = self.index, self._c
        return int(min(c.tick_hi[i], max(c.tick_lo[i], round(c.zero[i] + c.k[i] * q))))

    def decode(self, data: bytes) -> tuple[float, float]:
        """Joint angle [rad] and speed [rad/s] from Present Velocity + Position bytes."""
        i, c = self.index, self._c
        vel = int.from_bytes(data[0:4], "little", signed=True)
        pos = int.from_bytes(data[4:8], "little", signed=True)
        return float((pos - c.zero[i]) / c.k[i]), float(vel * c.v[i])

    def limited(self, q: float) -> float:
        """``q`` clamped into the joint limits [rad]."""
        return self._c.limited(self.index, q)

    @property
    def watchdog_supported(self) -> bool:
        """Whether its firmware has Bus Watchdog (98)."""
        return self.firmware is not None and self.joint.info.supports_bus_watchdog(self.firmware)
