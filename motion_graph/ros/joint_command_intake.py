"""Taking in ``/joint_commands`` messages: validate, count, warn, and give the new command.

Shared by the nodes that drive a body from ``sensor_msgs/JointState`` commands (the sim node
and the Dynamixel node), so that validation, the counters and the throttled warnings exist
once. It holds no ROS handles: the node passes its logger with each message.
:class:`JointCommandCounters` gives such a node the counters as its own attributes (read by
tests and diagnostics).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from sensor_msgs.msg import JointState

from motion_graph.ros.conversions import MessageError, joint_state_to_arrays

if TYPE_CHECKING:
    from rclpy.impl.rcutils_logger import RcutilsLogger

REJECTED_THROTTLE_S = 2.0
"""Shortest time [s] between two warnings about invalid messages."""
UNNAMED_THROTTLE_S = 5.0
"""Shortest time [s] between two warnings about messages that name none of the joints."""


class JointCommandIntake:
    """Turns ``/joint_commands`` messages into command arrays and counts them.

    Attributes:
        received: Messages accepted (they named at least one joint and were valid).
        rejected: Messages refused (invalid, or naming none of the joints).
    """

    def __init__(self) -> None:
        self.received = 0
        self.rejected = 0

    def take(
        self,
        msg: JointState,
        names: Sequence[str],
        index: Mapping[str, int],
        q: np.ndarray,
        dq: np.ndarray,
        logger: RcutilsLogger,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The command after ``msg``, or None (counted and warned about) if it is refused.

        Joints the message does not name keep their values from ``q`` and ``dq``.

        Args:
            msg: The ``/joint_commands`` message.
            names: The joint names, in array order (listed in the warning).
            index: Joint name -> position in the arrays.
            q: The current command positions [rad]; not modified.
            dq: The current command velocities [rad/s] (zeros to drop them); not modified.
            logger: Where to warn about a refused message.

        Returns:
            ``(q, dq)``, new arrays holding the command, or None if the message was refused.
        """
        q_new = q.copy()
        dq_new = dq.copy()
        try:
            n = joint_state_to_arrays(msg, index, q_new, dq_new)
        except MessageError as exc:
            self.rejected += 1
            logger.warning(f"/joint_commands rejected: {exc}",
                           throttle_duration_sec=REJECTED_THROTTLE_S)
            return None
        if n == 0:
            self.rejected += 1
            logger.warning(
                f"/joint_commands names none of the joints {list(names)} "
                f"(got {list(msg.name)})", throttle_duration_sec=UNNAMED_THROTTLE_S,
            )
            return None
        self.received += 1
        return q_new, dq_new


class JointCommandCounters:
    """Mixin: a node's ``commands_received`` and ``commands_rejected``, from ``self._intake``.

    The node sets ``self._intake`` to a :class:`JointCommandIntake` in its constructor.
    """

    _intake: JointCommandIntake

    @property
    def commands_received(self) -> int:
        """``/joint_commands`` messages accepted so far."""
        return self._intake.received

    @property
    def commands_rejected(self) -> int:
        """``/joint_commands`` messages refused so far (invalid, or naming no joint)."""
        return self._intake.rejected
