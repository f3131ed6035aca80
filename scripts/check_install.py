#!/usr/bin/env python3
"""Check an installed motion_graph the way ROS 2's tools find it; exit 1 on any problem.

Usage::

    python scripts/check_install.py PREFIX [--source DIR] [--start] [--module-under DIR]

Run it in the installation's environment: ``AMENT_PREFIX_PATH`` holding ``PREFIX`` and
``PYTHONPATH`` its ``site-packages`` (after ``. install/local_setup.sh`` of a colcon build,
or in the venv that pip installed into). It checks, in this order:

1. ``import motion_graph`` comes from ``PREFIX`` (or from ``--module-under``, for editable
   and symlinked installs);
2. ament_index_python finds the package at ``PREFIX`` (the marker
   ``share/ament_index/resource_index/packages/motion_graph``) and its share folder holds
   ``package.xml`` (a valid format-3 manifest named motion_graph) and every file of the
   source tree's ``launch/``, ``config/`` and ``urdf/`` (``--source``);
3. every console script of the distribution is found as launch_ros's
   ``ExecutableInPackage`` finds it: ``<get_package_prefix()>/lib/motion_graph`` exists and
   holds an executable file of that name;
4. the package's own launch runner finds the same share folder (``$(find-pkg-share)``),
   the same executables and the shipped launch files, and resolves every node of them;
5. with ``--start``: the executables start. ``motion-graph --help``, ``editor --help`` and
   ``motion-graph validate`` of the installed behaviours exit 0; the ROS node executables
   are started together (each under a node name of its own), must all appear on the ROS
   graph, and must exit 0 on SIGINT. Set ``ROS_DOMAIN_ID`` to keep them apart from others.

Prints one line per check and a last line ``install check: N problems``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PACKAGE = "motion_graph"
ROS_EXECUTABLES = ("motion_node", "sim_node", "person_sim", "recorder", "dynamixel_node")
"""The executables that are ROS nodes (started and looked for on the ROS graph)."""
DATA_DIRS = ("launch", "config", "urdf")
START_TIMEOUT_S = 90.0
"""How long the ROS executables may take to appear on the graph (imports on a loaded 2-core
machine take several seconds each; they start in parallel)."""
EXIT_TIMEOUT_S = 15.0


class Checker:
    """Collects problems; prints each check."""

    def __init__(self) -> None:
        self.problems: list[str] = []

    def check(self, ok: bool, what: str, detail: str = "") -> bool:
        """Print ``what`` as ok or FAIL (with ``detail``), keep a failure; return ``ok``."""
        print(f"{'ok  ' if ok else 'FAIL'} {what}{'' if ok or not detail else ': ' + detail}",
              flush=True)
        if not ok:
            self.problems.append(f"{what}: {detail}" if detail else what)
        return ok


def _under(path: Path, root: Path) -> bool:
    try:
        path.resolve().relative_to(root.resolve())
    except ValueError:
        return False
    return True


def console_scripts() -> dict[str, str]:
    """The installed distribution's console scripts: name -> ``module:function``."""
    from importlib.metadata import distribution

    return {ep.name: ep.value for ep in distribution(PACKAGE).entry_points
            if ep.group == "console_scripts"}


def check_module(c: Checker, prefix: Path, module_under: Path | None) -> None:
    """``import motion_graph`` comes from the install (or the given source tree)."""
    import motion_graph

    where = Path(motion_graph.__file__).resolve()
    root = module_under or prefix
    c.check(_under(where, root), f"import motion_graph from {root}", f"imported {where}")


def check_ament_index(c: Checker, prefix: Path, source: Path | None) -> Path | None:
    """ament_index_python finds the package at ``prefix`` with its share files; the share dir."""
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    try:
        found = Path(get_package_prefix(PACKAGE))
        share = Path(get_package_share_directory(PACKAGE))
    except Exception as exc:  # PackageNotFoundError, or AMENT_PREFIX_PATH unset
        c.check(False, "ament_index_python finds motion_graph", f"{type(exc).__name__}: {exc}")
        return None
    c.check(found.resolve() == prefix.resolve(), f"get_package_prefix() is {prefix}",
            f"got {found}")
    marker = prefix / "share/ament_index/resource_index/packages" / PACKAGE
    c.check(marker.is_file(), f"ament index marker {marker}")
    manifest = share / "package.xml"
    if c.check(manifest.is_file(), f"{manifest}"):
        try:
            from catkin_pkg.package import parse_package

            pkg = parse_package(str(manifest))
            c.check(pkg.name == PACKAGE and pkg.package_format == 3,
                    "share/motion_graph/package.xml is motion_graph's format-3 manifest",
                    f"name {pkg.name!r}, format {pkg.package_format}")
        except ImportError:
            print("skip package.xml validation (catkin_pkg not installed)")
        except Exception as exc:
            c.check(False, "share/motion_graph/package.xml parses", str(exc))
    if source is not None:
        want = sorted(p.relative_to(source).as_posix() for d in DATA_DIRS
                      for p in (source / d).rglob("*") if p.is_file())
        missing = [f for f in want if not (share / f).is_file()]
        c.check(not missing, f"share/motion_graph holds the {len(want)} files of "
                f"{', '.join(d + '/' for d in DATA_DIRS)}", f"missing {missing}")
    return share


def launch_ros_executable(name: str) -> Path:
    """Find ``name`` as launch_ros's ``ExecutableInPackage`` does (its error texts)."""
    from ament_index_python.packages import get_package_prefix

    libexec = Path(get_package_prefix(PACKAGE)) / "lib" / PACKAGE
    if not libexec.exists():
        raise LookupError(f"libexec directory '{libexec}' does not exist")
    found = shutil.which(name, path=str(libexec))
    if found is None:
        raise LookupError(f"executable '{name}' not found on the libexec directory '{libexec}'")
    return Path(found)


def check_executables(c: Checker, expected: list[str] | None) -> dict[str, Path]:
    """Every console script is found as launch_ros finds it; name -> path."""
    names = sorted(console_scripts())
    if expected is not None:
        c.check(names == sorted(expected), f"the distribution's console scripts are "
                f"{', '.join(sorted(expected))}", f"got {names}")
    out: dict[str, Path] = {}
    for name in names:
        try:
            out[name] = launch_ros_executable(name)
        except LookupError as exc:
            c.check(False, f"launch_ros finds {name}", str(exc))
        else:
            c.check(True, f"launch_ros finds {name} at {out[name]}")
    return out


def check_launch_runner(c: Checker, share: Path, exes: dict[str, Path]) -> None:
    """The package's launch runner finds what launch_ros finds (a checkout: its own files)."""
    from motion_graph import resources
    from motion_graph.ros.launch import commands, parser, substitutions

    # (an install older than resources.source_checkout() is checked as an install)
    checkout = getattr(resources, "source_checkout", lambda: None)()
    if checkout is not None:  # editable install: the runner reads the tree, runs the modules
        print(f"note: motion_graph runs from the source tree {checkout}: the launch runner "
              "uses its files and runs the modules (python -m)")
    want_share = checkout or share
    found = substitutions.find_package_share(PACKAGE)
    c.check(found.resolve() == want_share.resolve(),
            f"launch runner's $(find-pkg-share motion_graph) is {want_share}", f"got {found}")

    def runs(cmd: list[str], path: Path) -> bool:
        if checkout is not None:
            return cmd[:1] == [sys.executable] and cmd[1] in ("-m", "-c")
        return cmd == [str(path)]

    for name, path in exes.items():
        cmd = commands.executable_command(PACKAGE, name)
        c.check(runs(cmd, path), f"launch runner runs {name}"
                f"{' from the tree' if checkout else ' as launch_ros would'}",
                f"got {cmd}, launch_ros: {path}")
    for launch in sorted((share / "launch").glob("*.launch.yaml")):
        resolved = parser.resolve_launch_file(launch.name)
        c.check(resolved.resolve() == (want_share / "launch" / launch.name).resolve(),
                f"launch file {launch.name} resolves", f"got {resolved}")
        try:
            plan = parser.load_plan(launch.name, show_only=True)
            nodes = [n for n in plan.nodes if n.pkg == PACKAGE]
            cmds = {n.executable: commands.executable_command(n.pkg, n.executable) for n in nodes}
            bad = [cmd for exe, cmd in cmds.items() if exe not in exes or not runs(cmd, exes[exe])]
        except Exception as exc:
            c.check(False, f"launch runner loads {launch.name}", f"{type(exc).__name__}: {exc}")
            continue
        c.check(bool(nodes) and not bad,
                f"{launch.name}: the launch runner resolves its {len(nodes)} motion_graph nodes",
                f"commands {bad}")


def _run(c: Checker, what: str, cmd: list[str], cwd: Path) -> None:
    try:
        r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        c.check(False, what, "timed out after 120 s")
        return
    c.check(r.returncode == 0, what, f"exit {r.returncode}: {(r.stdout + r.stderr)[-2000:]}")


def check_start(c: Checker, exes: dict[str, Path], share: Path) -> None:
    """The executables start (see the module docstring, point 5)."""
    missing = [n for n in ("motion-graph", "editor", *ROS_EXECUTABLES) if n not in exes]
    if not c.check(not missing, "every executable to start is installed", f"missing {missing}"):
        return
    with tempfile.TemporaryDirectory(prefix="mg_install_start_") as tmp:
        work = Path(tmp)
        _run(c, "motion-graph --help", [str(exes["motion-graph"]), "--help"], work)
        _run(c, "editor --help", [str(exes["editor"]), "--help"], work)
        behaviors = sorted(str(p) for p in (share / "config" / "behaviors").glob("*.yaml"))
        _run(c, f"motion-graph validate of the {len(behaviors)} installed behaviours",
             [str(exes["motion-graph"]), "validate", *behaviors], work)
        _start_ros_nodes(c, exes, work)


def _start_ros_nodes(c: Checker, exes: dict[str, Path], work: Path) -> None:
    import rclpy
    from rclpy.context import Context

    tag = f"install_check_{os.getpid()}"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1",
               PYTHONFAULTHANDLER="1")  # a crash on exit shows its stack in the log
    procs: dict[str, tuple[subprocess.Popen[bytes], Path]] = {}
    context = Context()
    rclpy.init(context=context, args=[])
    probe = rclpy.create_node(f"{tag}_probe", context=context)
    try:
        for name in ROS_EXECUTABLES:
            log = work / f"{name}.log"
            args = [str(exes[name]), "--ros-args", "-r", f"__node:={tag}_{name}"]
            if name == "recorder":
                args += ["-p", f"path:={work / 'check.mcap'}"]
            with log.open("wb") as fh:
                procs[name] = (subprocess.Popen(args, cwd=work, env=env, stdout=fh,
                                                stderr=subprocess.STDOUT,
                                                stdin=subprocess.DEVNULL,
                                                start_new_session=True), log)
        want = {f"{tag}_{n}" for n in ROS_EXECUTABLES}
        seen: set[str] = set()
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline and not want <= seen:
            seen |= {n for n, _ in probe.get_node_names_and_namespaces()}
            if any(p.poll() is not None for p, _ in procs.values()):
                break
            time.sleep(0.2)
        for name, (proc, log) in procs.items():
            c.check(f"{tag}_{name}" in seen, f"{name} starts (its node is on the ROS graph)",
                    f"exit {proc.poll()}; log: {log.read_text(errors='replace')[-1500:]}")
    finally:
        for proc, _ in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for name, (proc, log) in procs.items():
            try:
                code = proc.wait(EXIT_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                code = proc.wait()
            text = log.read_text(errors="replace")
            c.check(code == 0 and "Traceback" not in text, f"{name} exits 0 on SIGINT",
                    f"exit {code}; log: {text[-1500:]}")
        probe.destroy_node()
        rclpy.shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    """Run the checks; return 0 when there is no problem, else 1."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("prefix", type=Path, help="install prefix (holds lib/ and share/)")
    ap.add_argument("--source", type=Path, help="source tree whose data files must be installed")
    ap.add_argument("--module-under", type=Path,
                    help="where `import motion_graph` must come from (default: PREFIX)")
    ap.add_argument("--executables", help="comma-separated console scripts expected")
    ap.add_argument("--start", action="store_true", help="also start the executables")
    args = ap.parse_args(argv)
    c = Checker()
    check_module(c, args.prefix, args.module_under)
    share = check_ament_index(c, args.prefix, args.source)
    expected = args.executables.split(",") if args.executables else None
    exes = check_executables(c, expected)
    if share is not None:
        check_launch_runner(c, share, exes)
        if args.start:
            check_start(c, exes, share)
    print(f"install check: {len(c.problems)} problems", flush=True)
    return 1 if c.problems else 0


if __name__ == "__main__":
    sys.exit(main())
