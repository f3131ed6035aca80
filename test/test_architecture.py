"""The package's architecture, read from its source (static: nothing here imports the package).

- the import graph of motion_graph's units (subpackages and top-level modules) has no cycle;
- every import between units is one that scripts/layers.py's LAYERS table allows;
- nothing outside motion_graph/ros/ imports rclpy or a ROS message package;
- the core (all but ros/ and the entry layers cli, demo, bench, testing) never imports
  motion_graph.ros;
- no module of motion_graph/ is over 600 lines;
- docs/images/layers.txt, the edge list of the picture in docs/design.md, is current.

Every ``import`` counts, wherever it is: function-local and ``TYPE_CHECKING`` ones too.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 600

# Data tables allowed over MAX_LINES (named in docs/design.md, "Layers"): none so far.
LONG_DATA_TABLES: set[str] = set()


def _layers() -> ModuleType:
    spec = importlib.util.spec_from_file_location("layers", ROOT / "scripts" / "layers.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("layers", module)
    spec.loader.exec_module(module)
    return module


layers = _layers()


def _edges() -> dict[tuple[str, str], list[str]]:
    return layers.import_edges()


def test_every_unit_is_in_the_layer_table() -> None:
    missing = [u for u in layers.units() if u not in layers.LAYERS]
    assert not missing, f"add these units to LAYERS in scripts/layers.py: {missing}"
    assert layers.ranks()  # the table itself has no cycle


def test_the_import_graph_of_the_units_has_no_cycle() -> None:
    assert layers.cycles(set(_edges())) == []


def test_imports_between_units_follow_the_layer_table() -> None:
    assert layers.violations(_edges()) == []


def test_the_core_never_imports_the_ros_layer() -> None:
    core = set(layers.LAYERS) - {"ros", *layers.ENTRY_LAYERS}
    bad = {
        e: places for e, places in _edges().items()
        if e[0] in core and e[1] == "ros"
    }  # fmt: skip
    assert not bad, bad
    for unit in core:  # and the table does not allow it either
        assert "ros" not in layers.LAYERS[unit], unit


def test_only_the_ros_layer_imports_rclpy_or_ros_messages() -> None:
    bad = []
    for path in layers.source_files():
        rel = path.relative_to(ROOT).as_posix()
        if rel.startswith("motion_graph/ros/"):
            continue
        for name, line in layers.imported_modules(path):
            top = name.split(".")[0]
            if top in layers.ROS_MODULES or top.endswith(layers.ROS_SUFFIXES):
                bad.append(f"{rel}:{line}: {name}")
    assert not bad, bad


def test_no_module_is_over_600_lines() -> None:
    long = {}
    for path in layers.source_files():
        rel = path.relative_to(ROOT).as_posix()
        n = len(path.read_text(encoding="utf-8").splitlines())
        if n > MAX_LINES and rel not in LONG_DATA_TABLES:
            long[rel] = n
    assert not long, f"split these modules (at most {MAX_LINES} lines): {long}"


def test_the_layer_picture_is_current() -> None:
    text = (ROOT / "docs" / "images" / "layers.txt").read_text(encoding="utf-8")
    assert text == layers.edge_list_text(_edges()), (
        "the imports changed: run `python scripts/layers.py --write` and commit "
        "docs/images/layers.svg and layers.txt"
    )
    assert (ROOT / "docs" / "images" / "layers.svg").is_file()
