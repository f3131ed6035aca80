"""The layers of motion_graph: what each subpackage may import, the imports there are, a picture.

    python scripts/layers.py            # check the imports against LAYERS, print what breaks
    python scripts/layers.py --write    # also redraw docs/images/layers.svg and its edge list

:data:`LAYERS` is the one table of allowed imports between the package's units (its
subpackages and top-level modules); ``test/test_architecture.py`` enforces it and checks
that the picture's edge list (``docs/images/layers.txt``) is current. The import graph is
read from the source with :mod:`ast` (every ``import`` anywhere in a file, function-local and
``TYPE_CHECKING`` ones included), so nothing is imported to draw it.
"""

from __future__ import annotations

import argparse
import ast
import graphlib
import itertools
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "motion_graph"
PICTURE = ROOT / "docs" / "images" / "layers.svg"
EDGE_LIST = ROOT / "docs" / "images" / "layers.txt"

CORE_FOUNDATIONS = ("errors", "geometry", "aot", "jit", "yaml_lines", "config_yaml", "resources")

#: Unit -> the units it may import. A unit is a subpackage (``graph``) or a top-level module
#: (``engine``) of motion_graph. Data flows inputs -> graph -> machine -> trajectories -> IK ->
#: body; ``spec`` (what a behaviour is) sits below both the loader and the runtime.
LAYERS: dict[str, tuple[str, ...]] = {
    # foundations: errors, rigid-body maths, the numba switch and its ahead-of-time build,
    # YAML and config reading
    "errors": (),
    "aot": (),
    "jit": ("aot",),
    "geometry": ("errors", "jit"),
    "yaml_lines": ("errors",),
    "config_yaml": ("errors", "yaml_lines"),
    "resources": ("errors",),
    # what a behaviour is: the model and the node-type registry
    "spec": ("errors",),
    # behaviour files, and the runtime that runs them
    "behavior": ("errors", "yaml_lines", "spec"),
    "graph": ("errors", "geometry", "spec"),
    "machine": ("errors", "geometry", "spec"),
    "trajectory": ("errors", "geometry"),
    "robot": ("errors", "geometry", "config_yaml"),
    "tf": ("errors", "geometry"),
    "ik": ("errors", "geometry", "aot", "jit", "robot"),
    "bodies": ("errors", "geometry", "config_yaml", "resources", "robot"),
    "sim": ("errors", "geometry"),
    "engine": (
        "errors", "geometry", "spec", "graph", "machine", "trajectory", "robot", "ik", "bodies",
    ),
    # running a behaviour on a body: start posture, holding, reload, inputs from a TF buffer
    "control": (
        *CORE_FOUNDATIONS, "spec", "behavior", "graph", "machine", "trajectory", "robot", "tf",
        "ik", "bodies", "sim", "engine",
    ),
    # the behaviour editor's backend; its no-ROS preview runs the behaviour on the kinematic body
    "editor": ("errors", "geometry", "yaml_lines", "resources", "spec", "behavior", "graph",
               "robot", "bodies", "sim", "engine", "control"),
    # the ROS layer: thin nodes over the core (and the editor's ROS side)
    "ros": (
        *CORE_FOUNDATIONS, "spec", "behavior", "graph", "machine", "trajectory", "robot", "tf",
        "ik", "bodies", "sim", "engine", "control", "editor",
    ),
    # entry layers: test helpers, demos, benchmarks, the command line
    "testing": (*CORE_FOUNDATIONS, "spec", "behavior", "graph", "robot", "bodies", "sim", "engine",
                "control", "ros"),
    "demo": (*CORE_FOUNDATIONS, "spec", "behavior", "graph", "machine", "trajectory", "robot",
             "tf", "ik", "bodies", "sim", "engine", "control", "ros"),
    "bench": (*CORE_FOUNDATIONS, "spec", "behavior", "graph", "machine", "trajectory", "robot",
              "tf", "ik", "bodies", "sim", "engine", "control", "ros", "demo", "testing"),
    "cli": (*CORE_FOUNDATIONS, "spec", "behavior", "graph", "robot", "engine", "control", "editor",
            "ros", "demo", "bench", "testing"),
}  # fmt: skip

#: The entry layers (everything else but ``ros`` is the core).
ENTRY_LAYERS = ("cli", "demo", "bench", "testing")

#: Top-level names of ROS client libraries and message packages (rclpy-dependent).
ROS_MODULES = ("rclpy", "rosidl_runtime_py", "rosidl_parser", "launch", "launch_ros", "tf2_ros")
ROS_SUFFIXES = ("_msgs", "_srvs", "_interfaces")


def unit_of(module: str) -> str | None:
    """The unit of a ``motion_graph`` module name (None for other packages or the root)."""
    parts = module.split(".")
    if parts[0] != "motion_graph" or len(parts) < 2:
        return None
    return parts[1]


def module_name(path: Path) -> str:
    """The dotted module name of a file of the package."""
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imported_modules(path: Path) -> list[tuple[str, int]]:
    """Every module a file imports (absolute names) with its line, wherever the import is."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out: list[tuple[str, int]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                name = ".".join([*base, *([node.module] if node.module else [])])
            else:
                name = node.module or ""
            if name == "motion_graph":  # from motion_graph import jit, graph, ...
                out += [(f"motion_graph.{a.name}", node.lineno) for a in node.names]
            else:
                out.append((name, node.lineno))
    return out


def source_files() -> list[Path]:
    """The package's Python files, sorted."""
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def import_edges() -> dict[tuple[str, str], list[str]]:
    """``(unit, imported unit)`` -> the places (``file:line``) that import it."""
    edges: dict[tuple[str, str], list[str]] = {}
    for path in source_files():
        src = unit_of(module_name(path))
        if src is None:
            continue
        for name, line in imported_modules(path):
            dst = unit_of(name)
            if dst is not None and dst != src:
                where = f"{path.relative_to(ROOT)}:{line}"
                edges.setdefault((src, dst), []).append(where)
    return edges


def units() -> list[str]:
    """The package's units, from the files there are."""
    return sorted({u for p in source_files() if (u := unit_of(module_name(p))) is not None})


def cycles(edges: Iterable[tuple[str, str]]) -> list[list[str]]:
    """Cycles of the graph (found with :mod:`graphlib`, each broken to find the next)."""
    succ: dict[str, set[str]] = {}
    for a, b in edges:
        succ.setdefault(a, set()).add(b)
    out: list[list[str]] = []
    while True:
        try:
            graphlib.TopologicalSorter(succ).prepare()
        except graphlib.CycleError as exc:
            cycle: list[str] = exc.args[1]  # consecutive nodes are joined by an edge
            out.append(sorted(set(cycle)))
            for a, b in itertools.pairwise(cycle):  # break it, look for the next
                if b in succ.get(a, ()):
                    succ[a].discard(b)
                    break
                if a in succ.get(b, ()):
                    succ[b].discard(a)
                    break
            continue
        return sorted({tuple(c): c for c in out}.values())


def ranks(table: Mapping[str, tuple[str, ...]] = LAYERS) -> dict[str, int]:
    """Each unit's layer: 0 for units that import nothing, else one above its highest import."""
    out: dict[str, int] = {}

    def rank(u: str, seen: frozenset[str]) -> int:
        if u in out:
            return out[u]
        if u in seen:
            raise ValueError(f"LAYERS has a cycle through {u!r}")
        below = [rank(d, seen | {u}) for d in table.get(u, ())]
        out[u] = 1 + max(below) if below else 0
        return out[u]

    for u in table:
        rank(u, frozenset())
    return out


def reduced(edges: Iterable[tuple[str, str]]) -> list[tuple[str, str]]:
    """The edges that no longer path implies (the transitive reduction of a DAG)."""
    edge_set = set(edges)
    succ: dict[str, set[str]] = {}
    for a, b in edge_set:
        succ.setdefault(a, set()).add(b)

    def reach(a: str, skip: tuple[str, str]) -> set[str]:
        seen: set[str] = set()
        todo = [b for b in succ.get(a, ()) if (a, b) != skip]
        while todo:
            v = todo.pop()
            if v not in seen:
                seen.add(v)
                todo += succ.get(v, ())
        return seen

    return sorted((a, b) for a, b in edge_set if b not in reach(a, (a, b)))


def edge_list_text(edges: Iterable[tuple[str, str]]) -> str:
    """The edge list file's text: one ``unit -> unit`` a line, sorted."""
    lines = [f"{a} -> {b}" for a, b in sorted(set(edges))]
    return (
        "# Imports between motion_graph's units (generated by scripts/layers.py --write;\n"
        "# test/test_architecture.py checks it is current). layers.svg draws these edges,\n"
        "# without the allowed ones that a longer path of allowed ones implies.\n"
        + "\n".join(lines)
        + "\n"
    )


def draw(edges: Iterable[tuple[str, str]], path: Path = PICTURE) -> None:
    """Draw the units by layer (bottom: imports nothing) and the import edges into ``path``."""
    import matplotlib  # heavy, and only needed for the picture

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    edge_set = set(edges)
    rank = ranks()
    layers: dict[int, list[str]] = {}
    for u in sorted(rank, key=lambda u: (rank[u], u)):
        layers.setdefault(rank[u], []).append(u)
    # Order each layer by the mean position of what it imports (fewer crossings).
    x: dict[str, float] = {}
    for r in sorted(layers):
        row = layers[r]

        def key(u: str) -> tuple[float, str]:
            below = [x[b] for a, b in edge_set if a == u and b in x]
            return (sum(below) / len(below) if below else 0.0, u)

        row.sort(key=key)
        for i, u in enumerate(row):
            x[u] = i - (len(row) - 1) / 2
    y = {u: float(rank[u]) for u in rank}
    width = max(len(r) for r in layers.values())
    plt.rcParams["svg.fonttype"] = "none"
    plt.rcParams["svg.hashsalt"] = "motion_graph"
    fig, ax = plt.subplots(figsize=(1.5 * width + 1, 1.1 * len(layers) + 1))
    allowed_edges = {(a, b) for a, b in edge_set if b in LAYERS.get(a, ())}
    shown = [
        e for e in (*reduced(allowed_edges), *sorted(edge_set - allowed_edges))
        if e[0] in x and e[1] in x
    ]
    for a, b in shown:
        allowed = b in LAYERS.get(a, ())
        span = y[a] - y[b]  # edges across several layers bend around the boxes between
        bend = 0.0 if abs(span) <= 1 else (0.25 if x[b] >= x[a] else -0.25)
        ax.annotate(
            "", xy=(x[b], y[b] + 0.18), xytext=(x[a], y[a] - 0.18),
            arrowprops={"arrowstyle": "->", "color": "0.45" if allowed else "red",
                        "linestyle": "-" if allowed else "--", "lw": 0.8,
                        "shrinkA": 2, "shrinkB": 2, "connectionstyle": f"arc3,rad={bend}"},
        )  # fmt: skip
    entry, ros = set(ENTRY_LAYERS), {"ros"}
    for u in rank:
        colour = "#f6d7a7" if u in entry else "#c8d9f0" if u in ros else "#d9ead3"
        box = {"boxstyle": "round,pad=0.3", "fc": colour, "ec": "0.3", "lw": 0.6}
        ax.text(x[u], y[u], u, ha="center", va="center", fontsize=9, bbox=box)
    ax.set_xlim(-width / 2 - 0.5, width / 2 + 0.5)
    ax.set_ylim(-0.6, max(layers) + 0.6)
    ax.axis("off")
    ax.set_title(
        "motion_graph: imports between units (an arrow points to what is imported)\n"
        "green: core, blue: ROS, orange: entry layers; red dashed: not allowed by LAYERS",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, metadata={"Date": None})
    plt.close(fig)


def violations(edges: Mapping[tuple[str, str], list[str]]) -> list[str]:
    """Imports the table does not allow, and units the table does not know."""
    out = [f"unit {u!r} is not in LAYERS (scripts/layers.py)" for u in units() if u not in LAYERS]
    for (a, b), places in sorted(edges.items()):
        if a in LAYERS and b not in LAYERS[a]:
            out.append(f"{a} may not import {b}: {', '.join(places)}")
    return out


def main(argv: list[str] | None = None) -> int:
    """Check the imports; with ``--write`` also redraw the picture and its edge list."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="redraw docs/images/layers.svg")
    args = ap.parse_args(argv)
    edges = import_edges()
    problems = violations(edges) + [f"cycle: {' <-> '.join(c)}" for c in cycles(edges)]
    for p in problems:
        print(p)
    if args.write:
        EDGE_LIST.write_text(edge_list_text(edges), encoding="utf-8")
        draw(edges)
        print(f"wrote {PICTURE.relative_to(ROOT)} and {EDGE_LIST.relative_to(ROOT)}")
    return 1 if problems and not args.write else 0


if __name__ == "__main__":
    sys.exit(main())
