"""Person frames that move faster than a person can are glitches: rejected and counted.

A tracker that mixes up two skeletons, or a depth estimate that slips to the wall behind the
person, makes a wrist or a head leap metres between two frames. Followed, that would swing
the character's arm at the IK's speed limit toward a point that is not a person.
:class:`PersonGlitchFilter` keeps the last accepted pose of every person frame and rejects a
new sample that is farther from it than ``max_speed_mps`` times the time between their
stamps (plus ``slack_m`` of measurement noise). A rejected sample is counted once (however
many ticks look it up) and the last accepted pose is used instead, with its own stamp, so
the graph's ``timeout_s`` still makes the part lost when the glitch lasts.

A track that really moved (the tracker re-identified someone elsewhere) is accepted again
once the last accepted sample is older than ``reset_after_s``: the next sample starts anew.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from motion_graph.errors import ParameterError
from motion_graph.graph import StampedPose

MAX_TRACKED_FRAMES = 4096
"""Most person frames remembered (frame names come from outside: bounded)."""


@dataclass(frozen=True)
class GlitchSettings:
    """What counts as a glitch.

    Attributes:
        max_speed_mps: Fastest a person frame may move [m/s]; a sprinter's hand is about
            10 m/s at most, walking people's hands below 3 m/s. 0 turns the filter off.
        slack_m: Noise allowed on top of the speed [m] (a frame may jitter by this much
            between two samples with the same or very close stamps).
        reset_after_s: A frame whose last accepted sample is older than this starts anew
            with its next sample [s].

    Raises:
        ParameterError: A setting is negative or not finite.
    """

    max_speed_mps: float = 5.0
    slack_m: float = 0.05
    reset_after_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("max_speed_mps", "slack_m", "reset_after_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ParameterError(name, v, "must be a finite number >= 0")


class PersonGlitchFilter:
    """Rejects person-frame samples that moved too fast (see the module docstring).

    Args:
        settings: What counts as a glitch.

    Attributes:
        rejected: Samples rejected since the start (each distinct sample counted once).
        last_glitch: The latest rejection in words ("" before the first).
    """

    def __init__(self, settings: GlitchSettings | None = None) -> None:
        self.settings = settings or GlitchSettings()
        self.rejected = 0
        self.last_glitch = ""
        self._accepted: dict[str, StampedPose] = {}
        self._rejected_stamp: dict[str, float] = {}

    def filter(self, frame: str, sample: StampedPose) -> StampedPose:
        """The sample to use for ``frame``: ``sample``, or the last accepted one if it leaps.

        Args:
            frame: The person frame (``r_wrist_1``).
            sample: Its newest pose in the world frame, with its stamp [s].
        """
        s = self.settings
        ref = self._accepted.get(frame)
        if s.max_speed_mps <= 0.0 or ref is None or sample.stamp_s - ref.stamp_s > s.reset_after_s:
            return self._accept(frame, sample)
        if sample.stamp_s < ref.stamp_s:
            return ref  # older than what was accepted: not news
        dt = sample.stamp_s - ref.stamp_s
        dx, dy, dz = (sample.pose.p - ref.pose.p).tolist()
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d <= s.max_speed_mps * dt + s.slack_m:
            return self._accept(frame, sample)
        if self._rejected_stamp.get(frame) != sample.stamp_s:
            self._rejected_stamp[frame] = sample.stamp_s
            self.rejected += 1
            speed = "instantly" if dt <= 0.0 else f"at {d / dt:.3g} m/s"
            self.last_glitch = (f"{frame} moved {d:.3g} m {speed} (limit {s.max_speed_mps:g} "
                                f"m/s): rejected")
        return ref

    def _accept(self, frame: str, sample: StampedPose) -> StampedPose:
        if frame not in self._accepted and len(self._accepted) >= MAX_TRACKED_FRAMES:
            self._forget_oldest()
        self._accepted[frame] = sample
        self._rejected_stamp.pop(frame, None)
        return sample

    def _forget_oldest(self) -> None:
        oldest = min(self._accepted, key=lambda f: self._accepted[f].stamp_s)
        del self._accepted[oldest]
        self._rejected_stamp.pop(oldest, None)

    def clear(self) -> None:
        """Forget every frame (the clock went back); the counters stay."""
        self._accepted.clear()
        self._rejected_stamp.clear()
