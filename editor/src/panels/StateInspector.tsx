// The selected state: name, description, initial, its motions and its transitions (in order:
// the first that fires wins).
import { editMachine, initialOf, nodesOf, statesOf } from "../view";
import { useEffect, useRef } from "react";
import { deleteStates, findState, outputNames, produce, renameState } from "../doc";
import { triggerKind, type TriggerKind } from "../format";
import type { BehaviorDoc, MotionDoc, Registry, Selection, StateDoc, TransitionDoc } from "../types";
import ConditionEditor, { defaultCondition, type ConditionContext } from "./ConditionEditor";
import { CommitField, NumberOrParamField, Row, Select, TextField } from "./fields";
import { NAME_RE } from "./NodeInspector";

interface Props {
  doc: BehaviorDoc;
  registry: Registry;
  name: string;
  selectedTransition: number | null;
  problems: string[];
  commit: (next: BehaviorDoc, mergeKey?: string) => void;
  onSelect: (s: Selection) => void;
  notify: (message: string, kind?: "error" | "info") => void;
}

const TRIGGERS: { kind: TriggerKind; label: string }[] = [
  { kind: "on", label: "motion done" },
  { kind: "after_s", label: "after time" },
  { kind: "when", label: "when condition" },
  { kind: "event", label: "on event" },
];

/** A state's ``emit`` as a list of names. */
function emitList(emit: string | string[] | undefined): string[] {
  return emit === undefined ? [] : typeof emit === "string" ? [emit] : emit;
}

export default function StateInspector({ doc, registry, name, selectedTransition, problems, commit, onSelect, notify }: Props) {
  const state = findState(doc, name);
  const picked = useRef<HTMLDivElement>(null);
  useEffect(() => {
    picked.current?.scrollIntoView({ block: "nearest" }); // (returns a promise in new browsers)
  }, [selectedTransition]);
  if (!state) return null;
  const params = Object.keys(doc.parameters ?? {});
  const ctx: ConditionContext = {
    nodes: nodesOf(doc).map((n) => n.name),
    states: statesOf(doc).map((s) => s.name),
    params,
  };

  const edit = (fn: (s: StateDoc) => void, mergeKey?: string) =>
    commit(produce(doc, (d) => fn(findState(d, name)!)), mergeKey && `state:${name}:${mergeKey}`);

  const rename = (to: string): boolean => {
    if (!NAME_RE.test(to)) {
      notify(`'${to}' is not a valid state name`);
      return false;
    }
    if (findState(doc, to)) {
      notify(`a state called '${to}' already exists`);
      return false;
    }
    commit(renameState(doc, name, to));
    onSelect({ kind: "state", name: to });
    return true;
  };

  const motions = state.motions ?? [];
  const transitions = state.transitions ?? [];
  const setMotion = (i: number, patch: Partial<MotionDoc>, drop: (keyof MotionDoc)[] = []) =>
    edit((s) => {
      const m = { ...s.motions![i], ...patch };
      for (const k of drop) delete m[k];
      s.motions![i] = m;
    }, `motion${i}`);
  const setTransition = (i: number, t: TransitionDoc) => edit((s) => void (s.transitions![i] = t), `transition${i}`);

  return (
    <div className="inspector-body" data-testid="state-inspector">
      <h3>
        State {initialOf(doc) === name && <span className="badge">initial</span>}
      </h3>
      <Row label="name">
        <CommitField value={state.name} onCommit={rename} testId="state-name" />
      </Row>
      <Row label="description">
        <TextField value={state.description ?? ""} onChange={(v) => edit((s) => (v ? (s.description = v) : delete s.description), "description")} />
      </Row>
      <Row label="emit" title="events sent out when a transition enters this state (comma-separated), e.g. released">
        <CommitField
          value={emitList(state.emit).join(", ")}
          placeholder="none"
          testId="state-emit"
          onCommit={(v) =>
            edit((s) => {
              const names = v.split(",").map((x) => x.trim()).filter((x) => x);
              if (names.length === 0) delete s.emit;
              else s.emit = names.length === 1 ? names[0] : names;
            })
          }
        />
      </Row>
      {initialOf(doc) !== name && (
        <button onClick={() => commit(produce(doc, (d) => void (editMachine(d).initial = name)))}>Make initial</button>
      )}
      {problems.map((m, i) => (
        <p className="problem-text" key={i}>
          {m}
        </p>
      ))}

      <h4>Motions</h4>
      {motions.map((m, i) => (
        <div className="card" key={i} data-testid={`motion-${i}`}>
          <Row label="part">
            <Select value={m.part} options={registry.body_parts} onChange={(v) => setMotion(i, { part: v })} />
          </Row>
          <Row label="target">
            <Select value={m.target} options={outputNames(doc)} onChange={(v) => setMotion(i, { target: v })} />
          </Row>
          <Row label="duration" unit="s">
            <NumberOrParamField value={m.duration_s} params={params} min={0} onChange={(v) => setMotion(i, { duration_s: v })} />
          </Row>
          <Row label="follow" unit="s" title="time to reach the target again after it moves; default: the duration">
            {m.follow_s === undefined ? (
              <button className="mini" onClick={() => setMotion(i, { follow_s: typeof m.duration_s === "number" ? m.duration_s : 0.5 })}>
                + follow_s
              </button>
            ) : (
              <>
                <NumberOrParamField value={m.follow_s} params={params} min={0} onChange={(v) => setMotion(i, { follow_s: v })} />
                <button className="mini" title="remove" onClick={() => setMotion(i, {}, ["follow_s"])}>
                  ×
                </button>
              </>
            )}
          </Row>
          <Row label="orientation" title="also track the target's orientation">
            <input
              type="checkbox"
              checked={Boolean(m.orientation)}
              onChange={(e) => (e.target.checked ? setMotion(i, { orientation: true }) : setMotion(i, {}, ["orientation"]))}
            />
          </Row>
          <Row label="freeze" title="take the target once and hold it: on entering the state (entry), or at every entry, loops included (loop)">
            <Select
              value={m.freeze ?? ""}
              options={["entry", "loop"]}
              allowEmpty="live target"
              testId={`motion-${i}-freeze`}
              onChange={(v) => (v === "entry" || v === "loop" ? setMotion(i, { freeze: v }) : setMotion(i, {}, ["freeze"]))}
            />
          </Row>
          <button className="mini danger" onClick={() => edit((s) => void s.motions!.splice(i, 1))}>
            remove motion
          </button>
        </div>
      ))}
      <button
        data-testid="add-motion"
        onClick={() =>
          edit((s) => {
            const used = new Set((s.motions ?? []).map((x) => x.part));
            const part = registry.body_parts.find((p) => !used.has(p)) ?? registry.body_parts[0] ?? "right_hand";
            s.motions = [...(s.motions ?? []), { part, target: outputNames(doc)[0] ?? "", duration_s: 1.0 }];
          })
        }
      >
        + motion
      </button>

      <h4>Transitions</h4>
      {transitions.map((t, i) => (
        <div
          className={`card${selectedTransition === i ? " picked" : ""}`}
          key={i}
          ref={selectedTransition === i ? picked : undefined}
          data-testid={`transition-card-${i}`}
          onClick={() => selectedTransition !== i && onSelect({ kind: "transition", state: name, index: i })}
        >
          <TransitionFields
            t={t}
            ctx={ctx}
            params={params}
            onChange={(nt) => setTransition(i, nt)}
          />
          <div className="card-actions">
            <button className="mini" disabled={i === 0} title="check earlier" onClick={() => edit((s) => void s.transitions!.splice(i - 1, 0, s.transitions!.splice(i, 1)[0]))}>
              ↑
            </button>
            <button
              className="mini"
              disabled={i === transitions.length - 1}
              title="check later"
              onClick={() => edit((s) => void s.transitions!.splice(i + 1, 0, s.transitions!.splice(i, 1)[0]))}
            >
              ↓
            </button>
            <button
              className="mini danger"
              onClick={(e) => {
                e.stopPropagation();
                edit((s) => void s.transitions!.splice(i, 1));
                onSelect({ kind: "state", name });
              }}
            >
              remove transition
            </button>
          </div>
        </div>
      ))}
      <button data-testid="add-transition" onClick={() => edit((s) => void (s.transitions = [...(s.transitions ?? []), { to: name, on: "motion_done" }]))}>
        + transition
      </button>
      <div className="actions">
        <button
          className="danger"
          data-testid="delete-state"
          onClick={() => {
            commit(deleteStates(doc, [name]));
            onSelect(null);
          }}
        >
          Delete state
        </button>
      </div>
    </div>
  );
}

function TransitionFields({
  t,
  ctx,
  params,
  onChange,
}: {
  t: TransitionDoc;
  ctx: ConditionContext;
  params: string[];
  onChange: (t: TransitionDoc) => void;
}) {
  const kind = triggerKind(t) ?? "on";
  const withTrigger = (k: TriggerKind): TransitionDoc => {
    const base: TransitionDoc = { to: t.to };
    if (t.guard) base.guard = t.guard;
    if (k === "after_s") base.after_s = 1.0;
    if (k === "on") base.on = "motion_done";
    if (k === "when") base.when = defaultCondition("seen", ctx);
    if (k === "event") base.event = "event";
    return base;
  };
  return (
    <>
      <Row label="to">
        <Select value={t.to} options={ctx.states} onChange={(v) => onChange({ ...t, to: v })} testId="transition-to" />
      </Row>
      <Row label="trigger">
        <select value={kind} onChange={(e) => onChange(withTrigger(e.target.value as TriggerKind))} data-testid="transition-trigger">
          {TRIGGERS.map((x) => (
            <option key={x.kind} value={x.kind}>
              {x.label}
            </option>
          ))}
        </select>
      </Row>
      {kind === "after_s" && (
        <Row label="after" unit="s">
          <NumberOrParamField value={t.after_s} params={params} min={0} onChange={(v) => onChange({ ...t, after_s: v })} />
        </Row>
      )}
      {kind === "event" && (
        <Row label="event">
          <TextField value={t.event ?? ""} onChange={(v) => onChange({ ...t, event: v })} />
        </Row>
      )}
      {kind === "when" && t.when && (
        <ConditionEditor value={t.when} ctx={ctx} onChange={(c) => onChange({ ...t, when: c })} testId="transition-when" />
      )}
      <Row label="guard" title="an extra condition that must also hold">
        {t.guard ? (
          <button
            className="mini"
            onClick={() => {
              const { guard: _drop, ...rest } = t;
              onChange(rest);
            }}
          >
            × remove guard
          </button>
        ) : (
          <button className="mini" onClick={() => onChange({ ...t, guard: defaultCondition("visits", ctx) })}>
            + guard
          </button>
        )}
      </Row>
      {t.guard && <ConditionEditor value={t.guard} ctx={ctx} onChange={(c) => onChange({ ...t, guard: c })} />}
    </>
  );
}
