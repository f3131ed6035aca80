"""Run-time bindings: an agent changes the source an input node reads, without a reload.

In the paper's words, input nodes "receive the target objects and parameters from the AI":
the behaviour file gives each ``frame``, ``person`` and ``object`` node a default source,
and an agent re-binds it while the behaviour runs
(:meth:`~motion_graph.graph.graph.TargetGraph.bind`):

* a ``frame`` or ``object`` node to another TF frame (an object is let go: it is read from
  TF from then on);
* a ``person`` node to a person id or to a rule of :data:`~motion_graph.graph.people.RULES`.

Which setting a binding replaces is the registry's ``NodeType.binding``. A source is checked
before anything changes (:func:`source_problem`); a bad one is refused with a
:class:`BindingError` that names what is expected and the valid choices.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from motion_graph.errors import MotionGraphError
from motion_graph.graph.people import RULES
from motion_graph.spec.node_types import NodeType


class BindingError(MotionGraphError, ValueError):
    """A binding was refused: unknown or unbindable node, or a malformed source.

    Args:
        message: What is wrong.
        valid: The valid choices, listed in the message when given.

    Attributes:
        valid: The valid choices (in the order given).
    """

    def __init__(self, message: str, valid: Iterable[str] | None = None) -> None:
        self.valid: tuple[str, ...] = () if valid is None else tuple(valid)
        text = message
        if valid is not None:
            text += "; valid: " + (", ".join(repr(v) for v in self.valid) or "(none)")
        super().__init__(text)


def frame_name_problem(value: object) -> str | None:
    """Why ``value`` is not a usable TF frame name (None when it is).

    A frame name is a non-empty string without white space and without a leading ``/``
    (tf2 refuses those).
    """
    if not isinstance(value, str):
        return f"a frame name must be a string, got {value!r}"
    if value and not value.startswith("/") and not any(c.isspace() for c in value):
        return None
    return f"a frame name must be non-empty, without spaces or a leading '/', got {value!r}"


def is_person_id(value: str) -> bool:
    """Whether ``value`` can be a person id: letters, digits and ``_`` (a REP-155 suffix)."""
    return bool(value) and all(c.isalnum() or c == "_" for c in value)


def source_problem(node_type: NodeType, value: object) -> str | None:
    """Why ``value`` cannot be the source of a node of type ``node_type`` (None when it can)."""
    if node_type.binding == "frame":
        return frame_name_problem(value)
    if node_type.binding == "person":
        if isinstance(value, str) and (value in RULES or is_person_id(value)):
            return None
        return (f"a person is a rule ({', '.join(RULES)}) or an id of letters, digits and _, "
                f"got {value!r}")
    return f"a {node_type.name} node cannot be re-bound"


@dataclass(frozen=True)
class Binding:
    """One bindable node and what it reads now.

    Attributes:
        node: Node name.
        type: Node type (``frame``, ``person``, ``object``).
        source: What it reads now: a frame name, a person id or rule.
        default: What the behaviour file says.
        current: For a person node, the id it read in the latest evaluation ("" when
            nobody); else the source.
        valid: Whether the node had a value in the latest evaluation (false: lost).
        size: For an object, its extent along its x, y, z axes [m] (None for the others).
    """

    node: str
    type: str
    source: str
    default: str
    current: str
    valid: bool
    size: tuple[float, float, float] | None = None

    def as_dict(self) -> dict[str, object]:
        """A plain dict (for JSON); ``size`` only for objects."""
        out: dict[str, object] = {"node": self.node, "type": self.type, "source": self.source,
                                  "default": self.default, "current": self.current,
                                  "valid": self.valid}
        if self.size is not None:
            out["size"] = list(self.size)
        return out
