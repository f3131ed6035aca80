// The editor's view of the backend's data: the node-type registry and behaviour documents.
// Field names follow the behaviour file format (docs/behavior-reference.md).

export type PortType = "pose" | "point" | "scalar";
export type SettingKind = "number" | "vector3" | "string" | "bool" | "enum";
export type Category = "input" | "transform" | "output";

export interface PortSpec {
  name: string;
  type: PortType;
  required: boolean;
  doc: string;
}

export interface SettingSpec {
  name: string;
  kind: SettingKind;
  default: unknown; // null: the file must give it
  minimum: number | null;
  maximum: number | null;
  choices: string[];
  unit: string;
  param_ok: boolean;
  doc: string;
}

export interface NodeTypeSpec {
  category: Category;
  output: PortType;
  inputs: PortSpec[];
  settings: SettingSpec[];
  doc: string;
}

export interface Registry {
  node_types: Record<string, NodeTypeSpec>;
  port_accepts: Record<string, string[]>;
  schema?: unknown;
  body_parts: string[];
}

export interface UiPos {
  x: number;
  y: number;
}

/** A number, or a reference to a behaviour parameter. */
export type NumberOrParam = number | { param: string };

export interface GraphNodeDoc {
  name: string;
  type: string;
  inputs?: Record<string, string>;
  ui?: UiPos;
  [setting: string]: unknown;
}

export type Condition = Record<string, unknown>;

export interface MotionDoc {
  part: string;
  target: string;
  duration_s: NumberOrParam;
  orientation?: boolean;
  follow_s?: NumberOrParam;
  freeze?: "entry" | "loop";
}

export interface TransitionDoc {
  to: string;
  after_s?: NumberOrParam;
  on?: string;
  when?: Condition;
  event?: string;
  guard?: Condition;
}

export interface StateDoc {
  name: string;
  description?: string;
  motions?: MotionDoc[];
  transitions?: TransitionDoc[];
  emit?: string | string[];
  ui?: UiPos;
}

export interface ParameterDoc {
  default: number;
  min: number;
  max: number;
  unit?: string;
  description?: string;
}

export interface BehaviorDoc {
  version: number;
  name: string;
  description?: string;
  parameters?: Record<string, ParameterDoc>;
  graph: { nodes: GraphNodeDoc[] };
  machine: { initial: string; states: StateDoc[] };
  [key: string]: unknown;
}

export interface Problem {
  line: number;
  message: string;
  path?: (string | number)[];
  node?: string | null;
  state?: string | null;
}

export type Selection =
  | { kind: "node"; name: string }
  | { kind: "edge"; target: string; port: string }
  | { kind: "state"; name: string }
  | { kind: "transition"; state: string; index: number }
  | null;
