"""A frozen target: an output's value taken once and held (a motion's ``freeze`` option).

The paper's following example updates the target "at fixed intervals while looping the state
machine": each pass through the state takes the target's value once and moves to it, and the
loop takes it again. A motion with ``freeze`` follows a :class:`FrozenTarget` instead of the
live output: :meth:`FrozenTarget.capture` (on entering the state) arms it, the first valid
value of the output after that is copied and held, whatever the output does later (moves,
is lost). :meth:`FrozenTarget.release` re-arms it (a re-bind of its source).
"""

from __future__ import annotations

from motion_graph.graph.values import Value


class FrozenTarget:
    """The held copy of a live output value.

    Args:
        live: The output node's live value.

    Attributes:
        value: The held copy: invalid until the first capture, then valid and unchanged
            until the next capture.
    """

    __slots__ = ("_armed", "live", "value")

    def __init__(self, live: Value) -> None:
        self.live = live
        self.value = Value(live.kind)
        self._armed = False

    @property
    def armed(self) -> bool:
        """Whether it waits for the live value to take (nothing held yet, or re-armed)."""
        return self._armed

    def capture(self) -> None:
        """Take the live value now if it is valid, else the first valid one after this."""
        self._armed = True
        self.update()

    def release(self) -> None:
        """Forget the held value: invalid until the live value is valid again, then held."""
        self.value.valid = False
        self._armed = True

    def update(self) -> None:
        """Per tick: copy the live value when armed and the live value is valid."""
        if not self._armed:
            return
        live, v = self.live, self.value
        if not live.valid:
            return
        v.pt, v.Rt, v.has_rotation = live.pt, live.Rt, live.has_rotation
        v.version += 1
        v.valid = True
        self._armed = False
