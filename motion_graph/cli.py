"""The ``motion-graph`` command line.

Subcommands:
    validate FILE...   check behaviour files; exit 0 when all are valid, else 2 with one
                       ``FILE:LINE: message`` per problem
    run-headless       run a behaviour with a scripted person, no ROS, and plot it
    demo               the main demo: the simulated character over ROS 2, recorded and
                       plotted (``--headless``: the core demo without ROS)
    bench              benchmarks (``--json`` for one JSON object)
    schema             print (or ``--write``) the behaviour-file JSON schema
    launch FILE [name:=value ...]
                       run a ROS 2 YAML launch file (the subset ``ros2 launch`` reads too);
                       Ctrl-C stops every node
    lifecycle NODE {configure,activate,deactivate,cleanup,shutdown,get}
                       drive a lifecycle node through its services, print its state
    editor [--port N] [--host H --token T] [--behaviors-dir DIR] [--no-ros] ...
                       the behaviour editor (web server + ROS node); see docs/editor.md
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from motion_graph.resources import CHARACTERS as CHARACTER_CHOICES

EXIT_OK = 0
EXIT_INVALID = 2


def _parse_params(items: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--param takes NAME=VALUE, got {item!r}")
        try:
            out[name] = float(value)
        except ValueError:
            raise SystemExit(f"--param {name}: {value!r} is not a number") from None
    return out


def cmd_validate(args: argparse.Namespace) -> int:
    """``motion-graph validate FILE...``."""
    from motion_graph.behavior import validate_files

    part_names = None
    if not args.no_part_map:
        from motion_graph.resources import character_part_map
        from motion_graph.robot import read_part_names

        part_names = read_part_names(args.part_map or character_part_map())
    problems = validate_files(args.files, part_names=part_names)
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} problem(s) in {len({p.file for p in problems})} file(s)",
              file=sys.stderr)
        return EXIT_INVALID
    print(f"ok: {len(args.files)} file(s) valid", file=sys.stderr)
    return EXIT_OK


def cmd_run_headless(args: argparse.Namespace) -> int:
    """``motion-graph run-headless``."""
    from motion_graph.demo.headless import run_headless

    run_headless(
        args.behavior,
        args.duration,
        Path(args.out),
        body=args.body,
        person=args.person,
        params=_parse_params(args.param),
        rate_hz=args.rate,
        realtime=args.realtime,
        character=args.character,
    )
    return EXIT_OK


def cmd_demo(args: argparse.Namespace) -> int:
    """``motion-graph demo``: the ROS 2 demo, or with ``--headless`` the core demo."""
    if args.headless:
        from motion_graph.demo.headless import main_demo

        return main_demo(Path(args.out), character=args.character)
    from motion_graph.demo.ros_demo import main_ros_demo

    return main_ros_demo(Path(args.out), duration_s=args.duration, body=args.body,
                         rate_hz=args.rate, behavior=args.behavior, character=args.character)


def cmd_bench(args: argparse.Namespace) -> int:
    """``motion-graph bench``."""
    from motion_graph.bench.runner import run_benchmarks

    if args.profile is not None:
        from motion_graph.bench.profile import profile_tick

        out = Path(args.profile)
        shares = profile_tick(out)
        print(f"call tree: {out / 'tick.html'}, {out / 'tick.txt'}")
        print("share of MotionEngine.tick (pyinstrument samples):")
        for name, share in shares:
            print(f"  {100 * share:5.1f} %  {name}")
        return EXIT_OK
    if args.results is not None:
        results = _read_results(Path(args.results))
    else:
        only = [n.strip() for n in args.only.split(",") if n.strip()] if args.only else None
        results = run_benchmarks(quick=args.quick, progress=not args.json,
                                 repeats=args.repeats, only=only)
    if args.json:
        print(json.dumps(results, indent=2, sort_keys=True))
    else:
        from motion_graph.bench.runner import format_table

        print(format_table(results))
    if args.compare is not None:
        from motion_graph.bench.stats import compare

        rows = compare(results, _read_results(Path(args.compare)))
        width = max((len(k) for k, _ in rows), default=0)
        print(f"against {args.compare} (new / old):", file=sys.stderr if args.json else sys.stdout)
        for key, text in rows:
            print(f"  {key.ljust(width)}  {text}", file=sys.stderr if args.json else sys.stdout)
    return EXIT_OK


def _read_results(path: Path) -> dict[str, object]:
    """A ``motion-graph bench --json`` output file.

    Raises:
        MotionGraphError: The file is missing or is not one JSON object.
    """
    from motion_graph.errors import MotionGraphError

    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise MotionGraphError(f"{path}: not a bench result file ({exc})") from exc
    if not isinstance(data, dict):
        raise MotionGraphError(f"{path}: expected one JSON object (bench --json output), "
                               f"got {type(data).__name__}")
    return data


def cmd_schema(args: argparse.Namespace) -> int:
    """``motion-graph schema``."""
    from motion_graph.behavior.schema import SCHEMA_PATH, build_schema, write_schema

    if args.write:
        write_schema()
        print(f"wrote {SCHEMA_PATH}", file=sys.stderr)
    else:
        print(json.dumps(build_schema(), indent=2))
    return EXIT_OK


def cmd_launch(args: argparse.Namespace) -> int:
    """``motion-graph launch FILE [name:=value ...]``."""
    from motion_graph.ros.launch.runner import run_launch_file

    # Options may also follow the launch arguments (argparse cannot mix them by itself).
    rest = [a for a in args.arguments if ":=" in a]
    flags = [a for a in args.arguments if ":=" not in a]
    if flags:
        late = argparse.ArgumentParser(prog="motion-graph launch FILE", add_help=False)
        _launch_options(late)
        more = late.parse_args(flags)
        for name in ("show_args", "print"):
            setattr(args, name, getattr(args, name) or getattr(more, name))
        for name in ("sigint_timeout", "sigterm_timeout"):
            if "--" + name.replace("_", "-") in " ".join(flags):
                setattr(args, name, getattr(more, name))
    return int(run_launch_file(
        args.file,
        rest,
        show_args=args.show_args,
        print_only=args.print,
        sigint_timeout_s=args.sigint_timeout,
        sigterm_timeout_s=args.sigterm_timeout,
    ))


def cmd_lifecycle(args: argparse.Namespace) -> int:
    """``motion-graph lifecycle NODE COMMAND``: prints the resulting state."""
    # late: the ROS layer (rclpy) is loaded only by the commands that use it
    from motion_graph.ros.lifecycle_client import main_command

    return main_command(args.node, args.command, timeout_s=args.timeout)


def cmd_editor(args: argparse.Namespace) -> int:
    """``motion-graph editor ...``: the ``editor`` executable's options, passed on."""
    if "--no-ros" in args.arguments:  # works where rclpy is not installed
        from motion_graph.editor.server import main as server_main

        return server_main(args.arguments)
    from motion_graph.ros.editor_main import main as editor_main

    return editor_main(args.arguments)


def _launch_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("-s", "--show-args", action="store_true",
                   help="list the file's arguments and exit")
    p.add_argument("-p", "--print", action="store_true",
                   help="print the commands that would run and exit")
    p.add_argument("--sigint-timeout", type=float, default=5.0,
                   help="on shutdown, wait this long after SIGINT before SIGTERM [s]")
    p.add_argument("--sigterm-timeout", type=float, default=3.0,
                   help="then wait this long after SIGTERM before SIGKILL [s]")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for tests and docs)."""
    p = argparse.ArgumentParser(prog="motion-graph", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    v = sub.add_parser("validate", help="check behaviour files")
    v.add_argument("files", nargs="+", help="behaviour YAML files")
    v.add_argument("--part-map", help="part map whose body parts the files may use "
                   "(default: the package's character)")
    v.add_argument("--no-part-map", action="store_true", help="do not check body-part names")
    v.set_defaults(fn=cmd_validate)

    r = sub.add_parser("run-headless", help="run a behaviour without ROS and plot it")
    r.add_argument("--behavior", default="wave", help="behaviour file or shipped name")
    r.add_argument("--duration", type=float, default=20.0, help="run time [s]")
    r.add_argument("--body", choices=("kinematic", "mujoco"), default="kinematic")
    r.add_argument("--person", choices=("demo", "sweep", "none"), default="demo",
                   help="scripted person: demo (walks up, offers a hand), sweep (hand moving)")
    r.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="set a behaviour parameter, e.g. mood=0.9")
    r.add_argument("--rate", type=float, default=200.0, help="control rate [Hz]")
    r.add_argument("--realtime", action="store_true", help="pace to the wall clock")
    r.add_argument("--character", choices=CHARACTER_CHOICES, default="hinge",
                   help="hinge (one-angle joints) or ball (ball-jointed, the paper's body)")
    r.add_argument("--out", default="out", help="folder for the plots")
    r.set_defaults(fn=cmd_run_headless)

    d = sub.add_parser("demo", help="the main demo: the simulated character over ROS 2")
    d.add_argument("--out", default="out", help="folder for plots and recordings")
    d.add_argument("--headless", action="store_true",
                   help="the core demo instead: no ROS, both example behaviours and a mood sweep")
    d.add_argument("--duration", type=float, default=30.0,
                   help="how long the ROS demo's story runs once the nodes are up [s]")
    d.add_argument("--body", choices=("mujoco", "kinematic"), default="mujoco",
                   help="the simulated body of the ROS demo")
    d.add_argument("--rate", type=float, default=100.0, help="control rate of the ROS demo [Hz]")
    d.add_argument("--behavior", default="greet_and_match",
                   help="behaviour the ROS demo runs (shipped name or file)")
    d.add_argument("--character", choices=CHARACTER_CHOICES, default="hinge",
                   help="the simulated character: hinge (one-angle joints) or ball "
                        "(ball-jointed shoulders, wrists, waist and neck: the paper's body)")
    d.set_defaults(fn=cmd_demo)

    b = sub.add_parser("bench", help="benchmarks")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--quick", action="store_true", help="short runs, one repeat (a smoke run)")
    b.add_argument("--repeats", type=int, default=None,
                   help="runs of each benchmark, each in a fresh process; every key is their "
                        "median (default 3, 1 with --quick)")
    b.add_argument("--only", metavar="NAMES", default=None,
                   help="comma-separated benchmarks to run: core, pink, scale, sim, dxl, ros "
                        "(latency), ros_node (the node's tick, memory, time to active), "
                        "ros_characters")
    b.add_argument("--compare", metavar="OLD.json", default=None,
                   help="also print each key's ratio against an earlier --json output")
    b.add_argument("--results", metavar="NEW.json", default=None,
                   help="take the results from this --json output instead of running")
    b.add_argument("--profile", metavar="DIR", default=None,
                   help="instead of the benchmarks, profile the control tick with pyinstrument "
                        "into DIR (tick.html, tick.txt) and print each part's share")
    b.set_defaults(fn=cmd_bench)

    s = sub.add_parser("schema", help="the behaviour-file JSON schema")
    s.add_argument("--write", action="store_true", help="regenerate the shipped schema file")
    s.set_defaults(fn=cmd_schema)

    la = sub.add_parser("launch", help="run a ROS 2 YAML launch file (no ros2 launch needed)")
    la.add_argument("file", help="launch file: a path, or a name in the package's launch/ "
                    "(sim.launch.yaml)")
    la.add_argument("arguments", nargs=argparse.REMAINDER, metavar="name:=value",
                    help="launch arguments")
    _launch_options(la)
    la.set_defaults(fn=cmd_launch)

    lc = sub.add_parser("lifecycle", help="change or read a lifecycle node's state")
    lc.add_argument("node", help="lifecycle node name, e.g. sim_node or /ns/motion_graph")
    lc.add_argument("command", choices=("configure", "activate", "deactivate", "cleanup",
                                        "shutdown", "get"))
    lc.add_argument("--timeout", type=float, default=10.0,
                    help="wait this long for the service and for each answer [s]")
    lc.set_defaults(fn=cmd_lifecycle)

    ed = sub.add_parser("editor", help="the behaviour editor (web server + ROS node)",
                        add_help=False)
    ed.add_argument("arguments", nargs=argparse.REMAINDER,
                    help="options of the editor executable (editor --help)")
    ed.set_defaults(fn=cmd_editor)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``motion-graph`` console script."""
    items = list(sys.argv[1:] if argv is None else argv)
    if items[:1] == ["editor"]:  # every option belongs to the editor (argparse would take -h)
        return cmd_editor(argparse.Namespace(arguments=items[1:]))
    args = build_parser().parse_args(items)
    from motion_graph.errors import MotionGraphError

    try:
        return int(args.fn(args))
    except MotionGraphError as exc:
        print(f"motion-graph: error: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
