"""package.xml declares a rosdep key for every third-party module the package imports.

An AST scan of motion_graph/ lists the top-level modules imported; :data:`IMPORT_KEYS` (the
one place mapping import names to rosdep keys) gives each its key, and package.xml must
declare exactly those keys (plus :data:`KEYS_WITHOUT_AN_IMPORT`). Every key must be one
checked to exist in ros/rosdistro (:data:`ROSDISTRO_KEYS`), so ``rosdep install`` resolves
it. Modules without a key (:data:`NO_KEY`) must be named in a package.xml comment and pinned
in requirements.txt, which the README's install path (``./dev``) installs.
"""

from __future__ import annotations

import ast
import functools
import importlib.util
import re
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE_DIR = REPO / "motion_graph"

ROS_PACKAGES = ("builtin_interfaces", "diagnostic_msgs", "geometry_msgs", "lifecycle_msgs",
                "rcl_interfaces", "rosgraph_msgs", "sensor_msgs", "std_msgs", "std_srvs",
                "tf2_msgs", "trajectory_msgs", "visualization_msgs", "ament_index_python",
                "rclpy", "pinocchio", "dynamixel_sdk")
"""ROS packages imported under their own name (their rosdep key is the package name)."""

IMPORT_KEYS: dict[str, str] = {
    **{name: name for name in ROS_PACKAGES},
    "numpy": "python3-numpy",
    "numba": "python3-numba",
    "yaml": "python3-yaml",
    "jsonschema": "python3-jsonschema",
    "matplotlib": "python3-matplotlib",
    "mujoco": "python3-mujoco-pip",
    "mcap": "mcap-ros2-support",  # no key of its own; mcap-ros2-support (pip) depends on it
    "mcap_ros2": "mcap-ros2-support",
    "uvicorn": "python3-uvicorn",
    "ruamel": "python3-ruamel.yaml",  # the editor's comment-keeping saves
    "pytest": "python3-pytest",  # motion_graph/testing only: a test dependency
}
"""Import name (top-level module) -> rosdep key."""

TEST_ONLY = {"pytest": "motion_graph/testing"}
"""Imports allowed only under a folder, whose key may then be a ``test_depend``."""

NO_KEY: dict[str, str] = {"starlette": "starlette", "anyio": "anyio"}
"""Imports without a rosdep key -> their PyPI requirement (pinned in requirements.txt)."""

OPTIONAL: dict[str, str] = {
    "hri_msgs": "ROS4HRI IdsList and EngagementLevel, used when installed (generated here)",
    "pink": "benchmark only (requirements-dev.txt)",
    "daqp": "benchmark only (requirements-dev.txt)",
    "pyinstrument": "profiler of motion-graph bench --profile (requirements-dev.txt)",
}
"""Imports the package works without: each must sit in a function or a try block."""

KEYS_WITHOUT_AN_IMPORT: dict[str, str] = {
    "rcl_lifecycle": "the C library under rclpy.lifecycle",
    "python3-serial": "pyserial, imported by dynamixel_sdk",
    "python3-websockets": "uvicorn's WebSocket protocol",
    "python3-hypothesis": "the property tests in test/",
}
"""Keys package.xml declares for a module the package does not import itself."""

ROSDISTRO_KEYS: dict[str, str] = {
    **{name: "kilted/distribution.yaml" for name in (*ROS_PACKAGES, "rcl_lifecycle")},
    **{key: "rosdep/python.yaml" for key in (
        "python3-numpy", "python3-numba", "python3-yaml", "python3-jsonschema",
        "python3-matplotlib", "python3-mujoco-pip", "mcap-ros2-support", "python3-uvicorn",
        "python3-websockets", "python3-serial", "python3-pytest", "python3-hypothesis",
        "python3-ruamel.yaml")},
}
"""Keys looked up in ros/rosdistro at commit 8468e88c (file where each is defined)."""


@functools.cache
def third_party_imports() -> dict[str, list[tuple[Path, ast.AST, list[ast.AST]]]]:
    """Top-level module -> where motion_graph/ imports it (file, node, ancestors)."""
    stdlib = set(sys.stdlib_module_names)
    found: dict[str, list[tuple[Path, ast.AST, list[ast.AST]]]] = {}

    def visit(node: ast.AST, path: Path, stack: list[ast.AST]) -> None:
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        for name in names:
            top = name.split(".")[0]
            if top not in stdlib and top != "motion_graph":
                found.setdefault(top, []).append((path, node, list(stack)))
        for child in ast.iter_child_nodes(node):
            visit(child, path, [*stack, node])

    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        visit(ast.parse(path.read_text("utf-8"), str(path)), path, [])
    return found


def declared() -> dict[str, set[str]]:
    """Dependency kind (exec, test, ...) -> keys, as catkin_pkg reads package.xml."""
    from catkin_pkg.package import parse_package

    pkg = parse_package(str(REPO / "package.xml"))
    assert pkg.name == "motion_graph" and pkg.package_format == 3
    pkg.validate()
    kinds = ("build_depends", "buildtool_depends", "build_export_depends", "exec_depends",
             "test_depends", "doc_depends")
    return {kind: {d.name for d in getattr(pkg, kind)} for kind in kinds}


def test_every_third_party_import_is_mapped() -> None:
    unknown = sorted(set(third_party_imports()) - set(IMPORT_KEYS) - set(NO_KEY)
                     - set(OPTIONAL))
    assert not unknown, (f"imports without an entry in IMPORT_KEYS, NO_KEY or OPTIONAL: "
                         f"{unknown}; find their rosdep key and declare it in package.xml")


def test_package_xml_declares_exactly_the_keys_of_the_imports() -> None:
    deps = declared()
    imports = third_party_imports()
    run_time = deps["exec_depends"]
    for name, key in IMPORT_KEYS.items():
        if name not in imports:
            continue
        where = {p.relative_to(REPO).as_posix() for p, _, _ in imports[name]}
        if name in TEST_ONLY:
            assert all(w.startswith(TEST_ONLY[name] + "/") for w in where), where
            assert key in run_time | deps["test_depends"], f"{name}: no depend on {key}"
        else:
            assert key in run_time, f"package.xml lacks <exec_depend>{key}</exec_depend> " \
                                    f"for `import {name}` ({', '.join(sorted(where))})"
    used = {IMPORT_KEYS[n] for n in imports if n in IMPORT_KEYS} | set(KEYS_WITHOUT_AN_IMPORT)
    stale = sorted(set().union(*deps.values()) - used)
    assert not stale, f"package.xml declares keys no import needs: {stale}"


def test_every_key_exists_in_rosdistro() -> None:
    keys = set().union(*declared().values())
    unknown = sorted(keys - set(ROSDISTRO_KEYS))
    assert not unknown, (f"not rosdep keys (not in ros/rosdistro's rosdep/*.yaml nor "
                         f"kilted/distribution.yaml as checked): {unknown}")


def test_modules_without_a_key_are_named_and_installed_by_dev() -> None:
    xml = (REPO / "package.xml").read_text("utf-8")
    comments = " ".join(re.findall(r"<!--(.*?)-->", xml, re.S))
    pinned = {re.split(r"[=<>~!\[ ]", line, maxsplit=1)[0].strip().lower()
              for line in (REPO / "requirements.txt").read_text("utf-8").splitlines()
              if line.strip() and not line.startswith("#")}
    for name, requirement in NO_KEY.items():
        assert re.search(rf"\b{name}\b", comments), f"package.xml does not say {name} has no key"
        assert requirement.lower() in pinned, f"requirements.txt does not pin {requirement}"


def test_optional_imports_are_guarded() -> None:
    for name, why in OPTIONAL.items():
        for path, _node, stack in third_party_imports().get(name, []):
            guarded = any(isinstance(a, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Try))
                          for a in stack)
            assert guarded, f"{path}: `import {name}` ({why}) runs at import time"


@pytest.mark.parametrize("name", sorted((set(IMPORT_KEYS) | set(NO_KEY))
                                         & set(third_party_imports())))
def test_the_dev_install_path_installs_every_required_import(name: str) -> None:
    assert importlib.util.find_spec(name) is not None, f"{name} is not installed here"
