"""The loader's third pass, part one: read the specs from the checked data.

:class:`Builder` turns what the schema accepted into the frozen specs of
:mod:`motion_graph.spec.behavior`, recording every name used (:class:`Ref`) for the checks
of :mod:`motion_graph.behavior.checks`. Its readers return None for what they cannot read
(the schema pass has said why).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from motion_graph.behavior.problems import Context, finite, fmt
from motion_graph.behavior.schema import CONDITION_KINDS, NODE_COMMON_KEYS, TRIGGER_KEYS
from motion_graph.spec.behavior import (
    FREEZE_MODES,
    AllCondition,
    AnyCondition,
    Condition,
    DistanceCondition,
    MachineSpec,
    MotionSpec,
    NodeSpec,
    NotCondition,
    Number,
    ParamCondition,
    ParameterSpec,
    ParamRef,
    StateSpec,
    TransitionSpec,
    ValidityCondition,
    VisitsCondition,
)
from motion_graph.spec.node_types import NODE_TYPES, SettingSpec
from motion_graph.yaml_lines import Path


@dataclass(frozen=True)
class Ref:
    """A name used somewhere that must exist: a node, state, parameter, output or part."""

    kind: str
    name: str
    path: Path
    # For parameters: the range the referring setting accepts (lo, hi, lo exclusive).
    bounds: tuple[float | None, float | None, bool] = (None, None, False)
    what: str = ""
    spatial: bool = False  # for nodes: must give a pose or point


@dataclass(frozen=True)
class NodeEntry:
    """A node as read, with where it is; ``ok`` is False when part of it was unreadable."""

    node: NodeSpec
    path: Path
    item: dict[str, Any]
    ok: bool


_PARAMETER_SETTING = "parameter"
"""The setting of ``parameter`` nodes that names a declared parameter."""


@dataclass
class Builder:
    """Reads the specs out of the data, recording the names they use in :attr:`refs`."""

    ctx: Context
    refs: list[Ref] = field(default_factory=list)

    # ---- small readers; None means "not readable" (the schema pass has said why)

    def unread(self, path: Path) -> None:
        """Record a value the schema accepted but the builder could not read (a bug)."""
        self.ctx.unread.append(path)

    def line(self, path: Path) -> int:
        """The line of the value at ``path``."""
        return self.ctx.lines.line(path)

    def number(
        self, v: object, path: Path, *, param_ok: bool, what: str,
        bounds: tuple[float | None, float | None, bool] = (None, None, False),
    ) -> Number | None:
        """A number, or ``{param: name}`` where allowed (recorded with its bounds)."""
        f = finite(v)
        if f is not None:
            return f
        if param_ok and isinstance(v, dict) and isinstance(v.get("param"), str) and len(v) == 1:
            self.refs.append(Ref("param", v["param"], (*path, "param"), bounds, what))
            return ParamRef(v["param"])
        return None

    def name(self, v: object) -> str | None:
        """A non-empty name, or None."""
        return v if isinstance(v, str) and v else None

    # ---- parameters

    def parameters(self, raw: object) -> dict[str, ParameterSpec]:
        """The declared parameters; their ranges and defaults checked."""
        out: dict[str, ParameterSpec] = {}
        if not isinstance(raw, dict):
            return out
        for name, p in raw.items():
            path: Path = ("parameters", name)
            self.ctx.current = path
            if not isinstance(p, dict):
                continue
            default = finite(p.get("default"))
            lo, hi = finite(p.get("min")), finite(p.get("max"))
            if default is None or lo is None or hi is None:
                continue
            if lo > hi:
                self.ctx.add((*path, "min"), f"min {fmt(lo)} is greater than max {fmt(hi)}",
                             where=path)
                continue
            if not lo <= default <= hi:
                self.ctx.add((*path, "default"), f"default {fmt(default)} is outside "
                             f"[min, max] = [{fmt(lo)}, {fmt(hi)}]", where=path)
                continue
            desc, unit = p.get("description", ""), p.get("unit", "")
            out[name] = ParameterSpec(
                name, default, lo, hi,
                description=desc if isinstance(desc, str) else "",
                unit=unit if isinstance(unit, str) else "",
                line=self.ctx.lines.key_line(path),
            )
        return out

    # ---- graph

    def nodes(self, raw: object) -> list[NodeEntry]:
        """Read the nodes; every named node is kept (so references to it resolve)."""
        return [
            self.node(item, path, name)
            for item, path, name in self.named_items(raw, ("graph", "nodes"), "node")
        ]

    def named_items(
        self, raw: object, at: Path, noun: str
    ) -> list[tuple[dict[str, Any], Path, str]]:
        """The mappings of a list that have a name, each name once (repeats reported)."""
        out: list[tuple[dict[str, Any], Path, str]] = []
        first: dict[str, int] = {}
        for i, item in enumerate(raw if isinstance(raw, list) else []):
            path: Path = (*at, i)
            self.ctx.current = path
            if not isinstance(item, dict):
                continue
            name = self.name(item.get("name"))
            if name is None:
                continue
            if name in first:
                self.ctx.add((*path, "name"), f"duplicate {noun} name {name!r} (first at line "
                             f"{first[name]}); {noun} names must be unique", where=path)
                continue
            first[name] = self.line(path)
            out.append((item, path, name))
        return out

    def node(self, item: dict[str, Any], path: Path, name: str) -> NodeEntry:
        """One node, its settings read against its type (defaults filled in)."""
        type_ = item.get("type")
        ok = isinstance(type_, str)
        type_name = type_ if isinstance(type_, str) else ""
        raw_inputs = item.get("inputs", {})
        inputs = (
            {k: v for k, v in raw_inputs.items() if isinstance(v, str)}
            if isinstance(raw_inputs, dict) else {}
        )
        settings: dict[str, object] = {}
        nt = NODE_TYPES.get(type_name)
        if nt is not None:
            for s in nt.settings:
                if s.name in item:
                    v = self.setting(s, item[s.name], (*path, s.name), f"{nt.name}.{s.name}")
                    if v is None:
                        ok = False
                    else:
                        settings[s.name] = v
                elif s.default is not None:
                    settings[s.name] = s.default
            ref = settings.get(_PARAMETER_SETTING)
            if nt.name == "parameter" and isinstance(ref, str):
                self.refs.append(Ref("param", ref, (*path, _PARAMETER_SETTING),
                                      what="the parameter node"))
            for s in nt.settings:
                part = settings.get(s.name)
                if s.body_part and isinstance(part, str) and part:
                    self.refs.append(Ref("part", part, (*path, s.name)))
        else:
            ok = False
            settings = {k: v for k, v in item.items() if k not in NODE_COMMON_KEYS}
        node = NodeSpec(name, type_name, inputs, settings, self.ui(item.get("ui")),
                        line=self.line(path))
        return NodeEntry(node, path, item, ok)

    def setting(self, s: SettingSpec, v: object, path: Path, what: str) -> object | None:
        """One setting of a node, read as its kind says."""
        if s.kind == "number":
            return self.number(v, path, param_ok=s.param_ok, what=what,
                               bounds=(s.minimum, s.maximum, False))
        if s.kind == "vector3":
            if isinstance(v, list) and len(v) == 3:
                xs = [finite(x) for x in v]
                if all(x is not None for x in xs):
                    return tuple(float(x) for x in xs if x is not None)
            return None
        if s.kind == "bool":
            return v if isinstance(v, bool) else None
        if s.kind == "enum":
            return v if isinstance(v, str) and v in s.choices else None
        return v if isinstance(v, str) and (v or s.may_be_empty) else None

    def ui(self, v: object) -> dict[str, float] | None:
        """The editor layout of a node or state (numbers only), or None."""
        if not isinstance(v, dict):
            return None
        out = {k: f for k, x in v.items() if (f := finite(x)) is not None}
        return out if len(out) == len(v) else None

    # ---- machine

    def machine(self, raw: object) -> MachineSpec | None:
        """The state machine, or None when it cannot be read."""
        if not isinstance(raw, dict):
            return None
        initial = self.name(raw.get("initial"))
        states = [
            self.state(item, path, name)
            for item, path, name in self.named_items(raw.get("states"), ("machine", "states"),
                                                     "state")
        ]  # fmt: skip
        if initial is not None:
            self.refs.append(Ref("state", initial, ("machine", "initial")))
        if initial is None or not states:
            return None
        return MachineSpec(initial, tuple(states), line=self.ctx.lines.key_line(("machine",)))

    def state(self, item: dict[str, Any], path: Path, name: str) -> StateSpec:
        """One state: its motions (one per part) and transitions."""
        motions: list[MotionSpec] = []
        parts: dict[str, int] = {}
        raw_motions = item.get("motions")
        for j, m in enumerate(raw_motions if isinstance(raw_motions, list) else []):
            mpath: Path = (*path, "motions", j)
            self.ctx.current = mpath
            motion = self.motion(m, mpath)
            if motion is None:
                continue
            if motion.part in parts:
                self.ctx.add((*mpath, "part"), f"body part {motion.part!r} already has a motion "
                             f"in state {name!r} (line {parts[motion.part]}); a state gives each "
                             "part at most one motion", where=mpath)
                continue
            parts[motion.part] = motion.line
            motions.append(motion)
        transitions: list[TransitionSpec] = []
        raw_tr = item.get("transitions")
        for j, t in enumerate(raw_tr if isinstance(raw_tr, list) else []):
            tpath: Path = (*path, "transitions", j)
            self.ctx.current = tpath
            tr = self.transition(t, tpath)
            if tr is not None:
                transitions.append(tr)
        desc = item.get("description", "")
        raw_emit = item.get("emit", [])
        emit = [raw_emit] if isinstance(raw_emit, str) else raw_emit
        return StateSpec(
            name, tuple(motions), tuple(transitions),
            description=desc if isinstance(desc, str) else "",
            ui=self.ui(item.get("ui")), line=self.line(path),
            emit=tuple(e for e in emit if isinstance(e, str) and e)
            if isinstance(emit, list) else (),
        )

    def motion(self, m: object, path: Path) -> MotionSpec | None:
        """One motion command, or None."""
        if not isinstance(m, dict):
            return None
        part, target = self.name(m.get("part")), self.name(m.get("target"))
        orientation = m.get("orientation", False)
        if part is not None:
            self.refs.append(Ref("part", part, (*path, "part")))
        if target is not None:
            self.refs.append(Ref("output", target, (*path, "target"),
                                  what="orientation" if orientation is True else ""))
        duration = self.number(m.get("duration_s"), (*path, "duration_s"), param_ok=True,
                               what="duration_s", bounds=(0.0, None, True))
        follow: Number | None = None
        if "follow_s" in m:
            follow = self.number(m["follow_s"], (*path, "follow_s"), param_ok=True,
                                 what="follow_s", bounds=(0.0, None, True))
            if follow is None:
                return None
        freeze = m.get("freeze", "")
        if part is None or target is None or duration is None or not isinstance(orientation, bool):
            return None
        if freeze != "" and freeze not in FREEZE_MODES:
            return None
        return MotionSpec(part, target, duration, orientation, follow, line=self.line(path),
                          freeze=str(freeze))

    def transition(self, t: object, path: Path) -> TransitionSpec | None:
        """One transition with its one trigger, or None."""
        if not isinstance(t, dict):
            return None
        to = self.name(t.get("to"))
        if to is not None:
            self.refs.append(Ref("state", to, (*path, "to")))
        guard = self.condition(t["guard"], (*path, "guard")) if "guard" in t else None
        triggers = [k for k in TRIGGER_KEYS if k in t]
        # Read every trigger given (so their references are checked), use the one.
        after = when = event = None
        if "after_s" in t:
            after = self.number(t["after_s"], (*path, "after_s"), param_ok=True, what="after_s",
                                bounds=(0.0, None, False))
        if "when" in t:
            when = self.condition(t["when"], (*path, "when"))
        if "event" in t:
            event = self.name(t["event"])
        if to is None or len(triggers) != 1 or ("guard" in t and guard is None):
            return None
        line = self.line(path)
        key = triggers[0]
        if key == "after_s":
            return None if after is None else TransitionSpec(
                to, "after", after_s=after, guard=guard, line=line)
        if key == "on":
            return None if t["on"] != "motion_done" else TransitionSpec(
                to, "motion_done", guard=guard, line=line)
        if key == "when":
            return None if when is None else TransitionSpec(
                to, "when", when=when, guard=guard, line=line)
        return None if event is None else TransitionSpec(
            to, "event", event=event, guard=guard, line=line)

    def condition(self, c: object, path: Path) -> Condition | None:
        """Read a condition, recording the names it uses; None when it is not readable."""
        if not isinstance(c, dict):
            return None
        kinds = [k for k in CONDITION_KINDS if k in c]
        if len(kinds) != 1:
            return None
        kind = kinds[0]
        line = self.line(path)
        v = c[kind]
        if kind == "distance":
            return self.distance(c, v, path, line)
        if kind == "param":
            return self.param_condition(c, v, path, line)
        if kind in ("lost", "seen"):
            if not isinstance(v, str):
                return None
            self.refs.append(Ref("node", v, (*path, kind)))
            return ValidityCondition(v, kind == "seen", line=line)
        if kind == "visits":
            return self.visits(c, v, path, line)
        if kind in ("all", "any"):
            if not isinstance(v, list) or not v:
                return None
            items = [self.condition(x, (*path, kind, j)) for j, x in enumerate(v)]
            parsed = tuple(x for x in items if x is not None)
            if len(parsed) != len(items):
                return None
            return AllCondition(parsed, line) if kind == "all" else AnyCondition(parsed, line)
        item = self.condition(v, (*path, "not"))
        return None if item is None else NotCondition(item, line)

    def distance(
        self, c: dict[str, Any], v: object, path: Path, line: int
    ) -> DistanceCondition | None:
        """A ``distance`` condition; one that can never hold is reported."""
        if isinstance(v, list):
            for j, n in enumerate(v):
                if isinstance(n, str):
                    self.refs.append(Ref("node", n, (*path, "distance", j), spatial=True))
        below = finite(c["below_m"]) if "below_m" in c else None
        above = finite(c["above_m"]) if "above_m" in c else None
        if (not isinstance(v, list) or len(v) != 2 or not all(isinstance(x, str) for x in v)
                or ("below_m" in c and below is None) or ("above_m" in c and above is None)
                or (below is None and above is None)):
            return None
        if below is not None and above is not None and below <= above:
            self.ctx.add(path, f"can never hold: the distance cannot be below {fmt(below)} m "
                         f"and above {fmt(above)} m at once")
        return DistanceCondition(str(v[0]), str(v[1]), below, above, line=line)

    def param_condition(
        self, c: dict[str, Any], v: object, path: Path, line: int
    ) -> ParamCondition | None:
        """A ``param`` condition; one that can never hold is reported."""
        if isinstance(v, str):
            self.refs.append(Ref("param", v, (*path, "param"), what="the condition"))
        above = finite(c["above"]) if "above" in c else None
        below = finite(c["below"]) if "below" in c else None
        if (not isinstance(v, str) or ("above" in c and above is None)
                or ("below" in c and below is None) or (above is None and below is None)):
            return None
        if above is not None and below is not None and below <= above:
            self.ctx.add(path, f"can never hold: {v!r} cannot be above {fmt(above)} and below "
                         f"{fmt(below)} at once")
        return ParamCondition(v, above, below, line=line)

    def visits(self, c: dict[str, Any], v: object, path: Path, line: int) -> VisitsCondition | None:
        """A ``visits`` condition."""
        since = c.get("since")
        if isinstance(v, str):
            self.refs.append(Ref("state", v, (*path, "visits")))
        if isinstance(since, str):
            self.refs.append(Ref("state", since, (*path, "since")))
        n = finite(c.get("at_least"))
        if (not isinstance(v, str) or n is None or not n.is_integer() or n < 1
                or (since is not None and not isinstance(since, str))):
            return None
        return VisitsCondition(v, int(n), since, line=line)
