"""The JSON Schema (draft 2020-12) of behaviour files, generated from the node-type registry.

The schema describes the whole file format of ``docs/design.md``. Each node type has its own
definition (``$defs/node_<type>``, selected with ``if``/``then`` on ``type``) listing its
settings (with ``description``, ``default``, ``minimum``/``maximum`` and the unit) and its
input ports, so an editor can build forms from it. Extra keywords, ignored by validators,
carry what JSON Schema has no word for:

- ``x-unit``: unit of a number (``"m"``, ``"s"``, ``"rad"``).
- ``x-category``, ``x-output``: a node type's category and the type of value it gives.
- ``x-port-type``, ``x-required``: an input port's value type and whether it must be connected.
- ``x-node-type``, ``x-ports-of``: which node type a definition (or its ``inputs``) belongs to.
- ``x-discriminator``: how the branches of a ``oneOf`` are told apart (by JSON type, or by
  which key is present), used by the loader to report the one branch the user meant.
- ``x-message``: the message to give when an ``anyOf`` fails.

The shipped copy is ``motion_graph/behavior/behavior.schema.json``; regenerate it with
``python -m motion_graph.behavior.schema --write`` after changing the registry.
"""

from __future__ import annotations

import argparse
import json
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

from motion_graph.spec.behavior import FREEZE_MODES, SUPPORTED_VERSIONS
from motion_graph.spec.node_types import NODE_TYPES, NodeType, SettingSpec

SCHEMA_PATH = Path(__file__).with_name("behavior.schema.json")
"""Where the shipped schema lives."""

NAME_PATTERN = "^[A-Za-z_][A-Za-z0-9_]*$"
"""Names of nodes, states and parameters: letters, digits and ``_``, not starting with a digit."""

NODE_COMMON_KEYS: tuple[str, ...] = ("inputs", "name", "type", "ui")
"""Keys every node entry may have besides its type's settings."""

CONDITION_KINDS: tuple[str, ...] = (
    "distance",
    "param",
    "lost",
    "seen",
    "visits",
    "all",
    "any",
    "not",
)
"""The key that names a condition's kind, e.g. ``{seen: person_head}``."""

TRIGGER_KEYS: tuple[str, ...] = ("after_s", "on", "when", "event")
"""The keys of a transition's trigger; exactly one is given."""
TRIGGER_LABELS: tuple[str, ...] = ("after_s", "on: motion_done", "when", "event")
"""How the triggers are written, for messages."""

Schema = dict[str, Any]

_REF = "#/$defs/"


def _ref(name: str, **extra: Any) -> Schema:
    return {"$ref": _REF + name, **extra}


def _with_unit(doc: str, unit: str) -> str:
    return f"{doc} [{unit}]" if unit else doc


def _number(
    doc: str,
    *,
    unit: str = "",
    minimum: float | None = None,
    maximum: float | None = None,
    exclusive_minimum: float | None = None,
    param_ok: bool = False,
    default: object = None,
    title: str = "",
) -> Schema:
    """A number setting, optionally one that ``{param: name}`` may stand in for."""
    plain: Schema = {"type": "number"}
    if minimum is not None:
        plain["minimum"] = minimum
    if exclusive_minimum is not None:
        plain["exclusiveMinimum"] = exclusive_minimum
    if maximum is not None:
        plain["maximum"] = maximum
    if unit:
        plain["x-unit"] = unit
    out: Schema = {}
    if title:
        out["title"] = title
    out["description"] = _with_unit(doc, unit) + (
        " A parameter may stand in: {param: name}." if param_ok else ""
    )
    if default is not None:
        out["default"] = default
    if unit:
        out["x-unit"] = unit
    if param_ok:
        out["oneOf"] = [plain, _ref("param_ref")]
        out["x-discriminator"] = {"kind": "type", "types": ["number", "object"]}
    else:
        out.update(plain)
    return out


def _vector3(unit: str) -> Schema:
    out: Schema = {
        "type": "array",
        "items": {"type": "number"},
        "minItems": 3,
        "maxItems": 3,
        "x-expect": "3 numbers [x, y, z]",
    }
    if unit:
        out["x-unit"] = unit
    return out


def _setting_schema(s: SettingSpec) -> Schema:
    default: object = list(s.default) if isinstance(s.default, tuple) else s.default
    if s.kind == "number":
        return _number(
            s.doc,
            unit=s.unit,
            minimum=s.minimum,
            maximum=s.maximum,
            param_ok=s.param_ok,
            default=default,
            title=s.name,
        )
    out: Schema = {"title": s.name, "description": _with_unit(s.doc, s.unit)}
    if default is not None:
        out["default"] = default
    if s.kind == "vector3":
        out.update(_vector3(s.unit))
    elif s.kind == "string":
        out.update({"type": "string"} if s.may_be_empty else {"type": "string", "minLength": 1})
    elif s.kind == "bool":
        out["type"] = "boolean"
    elif s.kind == "enum":
        out.update({"type": "string", "enum": list(s.choices)})
    else:  # pragma: no cover - the registry's SettingKind is closed
        raise ValueError(f"unknown setting kind {s.kind!r}")
    return out


def _node_type_schema(t: NodeType) -> Schema:
    clash = sorted({s.name for s in t.settings} & set(NODE_COMMON_KEYS))
    if clash:
        raise ValueError(f"node type {t.name!r}: setting names {clash} clash with node keys")
    ports: Schema = {}
    for p in t.inputs:
        ports[p.name] = {
            "type": "string",
            "description": (
                f"{p.doc + ' ' if p.doc else ''}Name of a node giving a {p.type}"
                f"{'' if p.required else ' (optional)'}."
            ),
            "x-port-type": p.type,
            "x-required": p.required,
        }
    props: Schema = {
        "name": _ref("name", description="Unique node name."),
        "type": {"const": t.name},
        "inputs": {
            "type": "object",
            "description": "Input port -> name of the node feeding it.",
            "properties": ports,
            "additionalProperties": False,
            "x-ports-of": t.name,
        },
        "ui": _ref("ui"),
    }
    for s in t.settings:
        props[s.name] = _setting_schema(s)
    required = ["name", "type", *(s.name for s in t.settings if s.required)]
    return {
        "title": t.name,
        "description": t.doc,
        "type": "object",
        "properties": props,
        "required": required,
        "additionalProperties": False,
        "x-node-type": t.name,
        "x-category": t.category,
        "x-output": t.output,
    }


def _node_schema() -> Schema:
    types = list(NODE_TYPES)
    branches: list[Schema] = [
        {
            "if": {"properties": {"type": {"const": name}}, "required": ["type"]},
            "then": _ref(f"node_{name}"),
        }
        for name in types
    ]
    settings = {s.name for t in NODE_TYPES.values() for s in t.settings}
    every_key = sorted({*NODE_COMMON_KEYS, *settings})
    branches.append(
        {
            "if": {"not": {"properties": {"type": {"enum": types}}, "required": ["type"]}},
            "then": {
                "properties": {k: True for k in every_key},
                "additionalProperties": False,
                "x-any-node": True,
            },
        }
    )
    return {
        "title": "node",
        "description": (
            "A node of the target graph. Its type decides its settings (keys next to type) "
            "and its input ports (under inputs)."
        ),
        "type": "object",
        "properties": {
            "name": _ref("name", description="Unique node name; motions name output nodes."),
            "type": {
                "type": "string",
                "enum": types,
                "description": "Node type.",
                "x-noun": "node type",
            },
        },
        "required": ["name", "type"],
        "allOf": branches,
    }


def _condition_schemas() -> dict[str, Schema]:
    name = _ref("name")
    threshold_m = {"type": "number", "minimum": 0.0, "x-unit": "m"}
    kinds: dict[str, Schema] = {
        "distance": {
            "description": "Distance between two nodes (pose or point) below and/or above [m].",
            "properties": {
                "distance": {
                    "type": "array",
                    "items": name,
                    "minItems": 2,
                    "maxItems": 2,
                    "description": "The two nodes [a, b].",
                    "x-expect": "a list of two node names [a, b]",
                },
                "below_m": {**threshold_m, "description": "Holds while closer than this [m]."},
                "above_m": {**threshold_m, "description": "Holds while farther than this [m]."},
            },
            "anyOf": [{"required": ["below_m"]}, {"required": ["above_m"]}],
            "x-message": "a distance condition needs below_m, above_m or both",
        },
        "param": {
            "description": "A behaviour parameter above and/or below a value (strict).",
            "properties": {
                "param": _ref("name", description="A declared parameter."),
                "above": {"type": "number", "description": "Holds while the value is above."},
                "below": {"type": "number", "description": "Holds while the value is below."},
            },
            "anyOf": [{"required": ["above"]}, {"required": ["below"]}],
            "x-message": "a param condition needs above, below or both",
        },
        "lost": {
            "description": "The node's value is missing or stale.",
            "properties": {"lost": _ref("name", description="A node of the graph.")},
        },
        "seen": {
            "description": "The node's value is present and fresh.",
            "properties": {"seen": _ref("name", description="A node of the graph.")},
        },
        "visits": {
            "description": (
                "The state was entered at least at_least times (since the last entry into since)."
            ),
            "properties": {
                "visits": _ref("name", description="State whose entries are counted."),
                "at_least": {"type": "integer", "minimum": 1, "description": "Entries needed."},
                "since": _ref("name", description="Count only entries after entering this state."),
            },
            "required": ["at_least"],
        },
        "all": {
            "description": "Every condition holds.",
            "properties": {
                "all": {"type": "array", "items": _ref("condition"), "minItems": 1},
            },
        },
        "any": {
            "description": "At least one condition holds.",
            "properties": {
                "any": {"type": "array", "items": _ref("condition"), "minItems": 1},
            },
        },
        "not": {
            "description": "The condition does not hold.",
            "properties": {"not": _ref("condition")},
        },
    }
    assert tuple(kinds) == CONDITION_KINDS
    out: dict[str, Schema] = {}
    for kind, body in kinds.items():
        schema: Schema = {"title": f"{kind} condition", "type": "object", **body}
        schema["required"] = [kind, *body.get("required", [])]
        schema["additionalProperties"] = False
        out[f"condition_{kind}"] = schema
    out["condition"] = {
        "title": "condition",
        "description": "A condition: a mapping with exactly one of " + ", ".join(CONDITION_KINDS),
        "oneOf": [_ref(f"condition_{k}") for k in CONDITION_KINDS],
        "x-discriminator": {
            "kind": "key",
            "keys": list(CONDITION_KINDS),
            "noun": "condition kind",
            "owner": "condition",
            "closed": True,
        },
    }
    return out


def _machine_schemas() -> dict[str, Schema]:
    duration = _number("Time to reach the target.", unit="s", exclusive_minimum=0.0, param_ok=True)
    motion: Schema = {
        "title": "motion",
        "description": "Move a body part to an output node's target in a given time.",
        "type": "object",
        "properties": {
            "part": {"type": "string", "minLength": 1, "description": "Body part (part map)."},
            "target": _ref("name", description="Name of an output node."),
            "duration_s": duration,
            "orientation": {
                "type": "boolean",
                "default": False,
                "description": "Track the target's orientation too (false: position only).",
            },
            "follow_s": _number(
                "Time to reach the target again after it moves (default: duration_s).",
                unit="s",
                exclusive_minimum=0.0,
                param_ok=True,
            ),
            "freeze": {
                "type": "string",
                "enum": list(FREEZE_MODES),
                "description": (
                    "Take the target's value once and hold it: entry (on entering the state "
                    "from another; kept through its loops) or loop (at every entry, loops "
                    "included). Absent: follow the live target."
                ),
            },
        },
        "required": ["part", "target", "duration_s"],
        "additionalProperties": False,
    }
    transition: Schema = {
        "title": "transition",
        "description": (
            "A transition; checked in order, the first that fires wins. Exactly one trigger: "
            + ", ".join(TRIGGER_LABELS)
            + "; an optional guard must hold too."
        ),
        "type": "object",
        "properties": {
            "to": _ref("name", description="State to enter."),
            "after_s": _number("Fires after this time in the state.", unit="s", minimum=0.0,
                               param_ok=True),
            "on": {
                "const": "motion_done",
                "description": "Fires when every motion of the state has reached its end time.",
            },
            "when": _ref("condition", description="Fires when the condition holds."),
            "event": {"type": "string", "minLength": 1, "description": "Fires on this event."},
            "guard": _ref("condition", description="Must hold too."),
        },
        "required": ["to"],
        "additionalProperties": False,
        "oneOf": [{"required": [k]} for k in TRIGGER_KEYS],
        "x-discriminator": {
            "kind": "key",
            "keys": list(TRIGGER_KEYS),
            "labels": list(TRIGGER_LABELS),
            "noun": "trigger",
            "owner": "transition",
        },
    }
    state: Schema = {
        "title": "state",
        "description": "A state: motions issued on entry, transitions in priority order.",
        "type": "object",
        "properties": {
            "name": _ref("name", description="Unique state name."),
            "description": {"type": "string"},
            "ui": _ref("ui"),
            "motions": {"type": "array", "items": _ref("motion"), "default": []},
            "transitions": {"type": "array", "items": _ref("transition"), "default": []},
            "emit": {
                "description": (
                    "Events sent out when a transition enters the state (for an agent or a "
                    "gripper; on ROS /motion_graph/emitted): a name or a list of names."
                ),
                "oneOf": [
                    {"type": "string", "minLength": 1},
                    {"type": "array", "items": {"type": "string", "minLength": 1}},
                ],
                "x-discriminator": {"kind": "type", "types": ["string", "array"]},
            },
        },
        "required": ["name"],
        "additionalProperties": False,
    }
    machine: Schema = {
        "title": "machine",
        "description": "The state machine.",
        "type": "object",
        "properties": {
            "initial": _ref("name", description="The state to start in."),
            "states": {"type": "array", "items": _ref("state"), "minItems": 1},
        },
        "required": ["initial", "states"],
        "additionalProperties": False,
    }
    return {"motion": motion, "transition": transition, "state": state, "machine": machine}


def build_schema() -> Schema:
    """Generate the behaviour-file schema from the node-type registry.

    Returns:
        A fresh JSON Schema (draft 2020-12) as plain dicts and lists.
    """
    defs: Schema = {
        "name": {
            "type": "string",
            "pattern": NAME_PATTERN,
            "description": "A name: letters, digits and _, not starting with a digit.",
        },
        "param_ref": {
            "title": "parameter reference",
            "description": "Read the number from a behaviour parameter at run time.",
            "type": "object",
            "properties": {"param": _ref("name", description="A declared parameter.")},
            "required": ["param"],
            "additionalProperties": False,
        },
        "ui": {
            "description": "Editor layout ({x: .., y: ..}); ignored by the runtime.",
            "type": "object",
            "additionalProperties": {"type": "number"},
        },
        "parameter": {
            "title": "parameter",
            "description": "A behaviour parameter, settable at run time within [min, max].",
            "type": "object",
            "properties": {
                "default": {"type": "number", "description": "Value before anyone sets it."},
                "min": {"type": "number", "description": "Smallest accepted value."},
                "max": {"type": "number", "description": "Largest accepted value."},
                "description": {"type": "string", "description": "What it changes."},
                "unit": {"type": "string", "description": "Unit of the value, e.g. s."},
            },
            "required": ["default", "min", "max"],
            "additionalProperties": False,
        },
        "node": _node_schema(),
    }
    for t in NODE_TYPES.values():
        defs[f"node_{t.name}"] = _node_type_schema(t)
    defs.update(_condition_schemas())
    defs.update(_machine_schemas())
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "motion_graph behaviour",
        "description": (
            "A behaviour: a target graph computing targets in space and a state machine "
            "issuing (body part, target, duration) motions. Generated from the node-type "
            "registry; do not edit by hand."
        ),
        "type": "object",
        "properties": {
            "version": {
                "enum": list(SUPPORTED_VERSIONS),
                "description": "File format version.",
                "x-noun": "version",
            },
            "name": {"type": "string", "minLength": 1, "description": "Behaviour name."},
            "description": {"type": "string", "description": "What the behaviour does."},
            "parameters": {
                "type": "object",
                "description": "Behaviour parameters by name, settable at run time.",
                "propertyNames": _ref("name"),
                "additionalProperties": _ref("parameter"),
            },
            "graph": {
                "type": "object",
                "description": "The target graph.",
                "properties": {"nodes": {"type": "array", "items": _ref("node")}},
                "required": ["nodes"],
                "additionalProperties": False,
            },
            "machine": _ref("machine"),
        },
        "required": ["version", "name", "graph", "machine"],
        "additionalProperties": False,
        "$defs": defs,
    }


def schema_text() -> str:
    """Return the schema as the JSON text that is shipped (2-space indent, final newline)."""
    return json.dumps(build_schema(), indent=2, ensure_ascii=False) + "\n"


@lru_cache(maxsize=1)
def behavior_schema() -> Schema:
    """Return the generated schema (built once; do not modify the result)."""
    return build_schema()


@lru_cache(maxsize=1)
def validator() -> Any:
    """Return a ``jsonschema`` draft 2020-12 validator for the generated schema (built once)."""
    from jsonschema import Draft202012Validator  # heavy (~150 ms): only when validating

    return Draft202012Validator(behavior_schema())


def write_schema(path: Path = SCHEMA_PATH) -> Path:
    """Write the generated schema to ``path`` (default: the shipped copy).

    Args:
        path: Where to write.

    Returns:
        The path written.
    """
    path.write_text(schema_text(), encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    """Print the schema, or write/check the shipped copy.

    Args:
        argv: Command-line arguments (default: ``sys.argv[1:]``).

    Returns:
        Exit status: 0, or 1 when ``--check`` finds the shipped file out of date.
    """
    parser = argparse.ArgumentParser(
        prog="python -m motion_graph.behavior.schema",
        description="Generate the behaviour-file JSON Schema from the node-type registry.",
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--write", action="store_true", help=f"write {SCHEMA_PATH.name}")
    group.add_argument(
        "--check", action="store_true", help=f"exit 1 when {SCHEMA_PATH.name} is out of date"
    )
    args = parser.parse_args(argv)
    text = schema_text()
    if args.write:
        write_schema()
        print(f"wrote {SCHEMA_PATH}")
        return 0
    if args.check:
        shipped = SCHEMA_PATH.read_text(encoding="utf-8") if SCHEMA_PATH.exists() else ""
        if shipped != text:
            print(f"{SCHEMA_PATH} is out of date; run with --write", file=sys.stderr)
            return 1
        return 0
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
