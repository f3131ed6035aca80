"""The main demo over ROS 2: a simulated character greets a simulated person, then matches hands.

``motion-graph demo`` runs ``launch/sim.launch.yaml`` (through ``motion-graph launch``, as a
child process group) with

* ``sim_node``: the character's body (MuJoCo physics by default), on ``/joint_states`` and TF;
* ``person_sim``: the scripted person (walks up, offers a hand and moves it, leaves);
* ``motion_node``: the behaviour ``greet_and_match`` (wave while the person approaches, match
  hands when they offer one) at the control rate given;
* ``recorder``: every topic of the run into ``out/ros_demo.mcap`` (Foxglove, ``ros2 bag``).

The demo process itself is an :class:`~motion_graph.ros.observer.Observer`: it waits for
the motion node to become active, restarts the person's script so the story starts from
the beginning, prints every state change from ``/motion_graph/state`` (with the person's
distance), and after ``duration_s`` stops the launch (SIGINT, so the recorder finalises its
file). It then reads the recording back and plots the right hand against its targets
through the states (``out/ros_demo.png``), computed from the recorded ``/joint_states``,
``/joint_commands``, ``target/<name>`` frames and state messages.

The nodes' own output goes to ``out/ros_demo_launch.log``. Discovery is limited to this
machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless the variable is already set,
so the demo never commands a robot on the network.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from motion_graph.errors import MotionGraphError

BEHAVIOR = "greet_and_match"
LAUNCH_FILE = "sim.launch.yaml"
RECORDING = "ros_demo.mcap"
PLOT = "ros_demo.png"
LAUNCH_LOG = "ros_demo_launch.log"
PERSON_NODE = "/person_sim"
MOTION_NODE = "motion_graph"
PLOT_JOINTS = ("r_shoulder_pitch", "r_shoulder_roll", "r_elbow")


class DemoError(MotionGraphError):
    """The ROS demo could not run (ROS missing, a node did not start, no recording)."""


def ros_available() -> str | None:
    """None when the ROS layer imports, else the reason it does not."""
    try:
        import motion_graph.ros.observer  # noqa: F401
    except ImportError as exc:
        return str(exc)
    return None


class _Printer:
    """Prints demo lines from several threads, with the time since the story started."""

    def __init__(self, out: TextIO) -> None:
        self.out = out
        self.t0: float | None = None
        self._lock = threading.Lock()

    def say(self, text: str, t_s: float | None = None) -> None:
        with self._lock:
            if t_s is None or self.t0 is None:
                self.out.write(f"  {text}\n")
            else:
                self.out.write(f"  t={t_s - self.t0:6.2f} s  {text}\n")
            self.out.flush()


def _start_launch(out_dir: Path, args: list[str], log: Path) -> subprocess.Popen[bytes]:
    cmd = [sys.executable, "-m", "motion_graph.cli", "launch", LAUNCH_FILE, *args]
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    fh = log.open("wb")
    try:
        return subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env, start_new_session=True)
    finally:
        fh.close()


def _stop_launch(proc: subprocess.Popen[bytes], timeout_s: float = 20.0) -> int | None:
    """SIGINT the launch (it stops its nodes in order); SIGKILL the group if it hangs."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout_s)
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    try:
        return proc.wait(5.0)
    except subprocess.TimeoutExpired:
        return None


def _tail(path: Path, lines: int = 25) -> str:
    try:
        text = path.read_text(errors="replace").splitlines()
    except OSError:
        return "(no log)"
    return "\n".join(text[-lines:])


def _script_text(person: Any, t_s: float) -> str:
    """Where the scripted person is at script time ``t_s`` (what person_sim plays)."""
    end = float(person.end_s)
    parts = person.parts(t_s % end if end > 0 else t_s)  # person_sim loops the script
    if not parts:
        return "(person: not there)"
    head = parts["head"].p
    text = f"(person: {math.hypot(float(head[0]), float(head[1])):.2f} m away"
    wrist = parts["r_wrist"].p
    if float(wrist[2]) > 1.0:
        text += ", hand offered"
    return text + ")"


def run_ros_demo(
    out_dir: Path,
    *,
    duration_s: float = 30.0,
    behavior: str = BEHAVIOR,
    body: str = "mujoco",
    rate_hz: float = 100.0,
    startup_timeout_s: float = 90.0,
    out: TextIO | None = None,
    character: str = "hinge",
) -> dict[str, Any]:
    """Run the simulated ROS demo; return a summary (paths, states, matching error).

    Args:
        out_dir: Folder for the recording, the plot and the nodes' log.
        duration_s: How long the story runs once the motion node is active [s].
        behavior: Behaviour the motion node runs (a shipped name or a file).
        body: ``mujoco`` or ``kinematic``.
        rate_hz: Control rate of the motion node [Hz].
        startup_timeout_s: Longest wait for the nodes to come up [s].
        out: Where to print (default stdout).
        character: ``hinge`` or ``ball`` (the ball-jointed character).

    Raises:
        DemoError: ROS is not importable, a node did not start, or nothing was recorded.
    """
    stream = out or sys.stdout
    why = ros_available()
    if why is not None:
        raise DemoError(
            f"the ROS demo needs rclpy and the generated tf2_msgs ({why}); `./dev setup` "
            "installs them, `motion-graph demo --headless` runs the core demo without ROS")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    # ROS is optional: loaded only for the ROS runs
    from motion_graph.ros.observer import Observer, StateChange
    from motion_graph.sim.person import demo_person

    out_dir.mkdir(parents=True, exist_ok=True)
    mcap = (out_dir / RECORDING).resolve()
    log = out_dir / LAUNCH_LOG
    mcap.unlink(missing_ok=True)  # the recorder never overwrites; this file is the demo's own
    p = _Printer(stream)
    launch_args = [f"behavior:={behavior}", f"rate:={rate_hz:g}", f"body:={body}",
                   f"character:={character}", f"record:={mcap}"]
    # The person starts parked after the script's end (absent) and is restarted once the
    # motion node runs, so the story starts at 0 whatever the start-up time.
    person = demo_person()
    launch_args += [f"person_start_s:={person.end_s:g}", "person_loop:=false"]
    p.say(f"starting {LAUNCH_FILE} {' '.join(launch_args)}")
    p.say(f"  sim_node ({body} body, {character} character), person_sim, motion_node "
          f"({behavior}, {rate_hz:g} Hz), "
          f"recorder; node output in {log}")
    last_state: list[str] = []

    def on_state(change: StateChange) -> None:
        before = last_state[-1] if last_state else ""
        last_state.append(change.state)
        if change.state == before:
            return
        context = "" if p.t0 is None else _script_text(person, change.t_s - p.t0)
        if before:
            p.say(f"{before:>8} -> {change.state:<8}  {context}", change.t_s)
        else:
            p.say(f"motion node active, state {change.state}", change.t_s)

    proc = _start_launch(out_dir, launch_args, log)
    # State changes only: the demo process stays light (the nodes share 2 cores here).
    obs = Observer("motion_graph_demo", tf=False, joint_states=False, on_state=on_state)
    summary: dict[str, Any] = {"recording": mcap, "log": log}
    t0_ns: int | None = None
    try:
        if not obs.wait_until(lambda: obs.state is not None or proc.poll() is not None,
                              startup_timeout_s, poll_s=0.1) or proc.poll() is not None:
            raise DemoError(f"the motion node did not become active; log:\n{_tail(log)}")
        obs.set_parameters_or_raise(PERSON_NODE, {"loop": True, "start_s": 0.0})
        p.t0 = time.monotonic()
        t0_ns = time.time_ns()  # the recorder stamps messages with the system clock
        p.say("person script started: walks up (1-4 s), steps aside (6-9 s), offers a hand "
              "(10 s) and moves it (11-17 s), drops it (18 s), leaves (20-23.5 s)", p.t0)
        end = p.t0 + duration_s
        try:
            while time.monotonic() < end:
                if proc.poll() is not None:
                    raise DemoError(f"the launch exited early (code {proc.returncode}); "
                                    f"log:\n{_tail(log)}")
                time.sleep(0.1)
            p.say(f"{duration_s:g} s done; stopping the nodes", time.monotonic())
        except KeyboardInterrupt:  # Ctrl-C: stop early, still finish the recording and plot
            p.say("interrupted; stopping the nodes", time.monotonic())
    finally:
        obs.close()
        code = _stop_launch(proc)
    if code not in (0, None):
        p.say(f"warning: the launch exited with {code}; see {log}")
    for line in log.read_text(errors="replace").splitlines():
        if "wrote" in line and "messages to" in line:
            p.say(line.split("] ", 2)[-1])
    summary.update(_plot(mcap, out_dir / PLOT, behavior, body, rate_hz, p, t0_ns, character))
    return summary


def _plot(mcap: Path, png: Path, behavior: str, body: str, rate_hz: float,
          p: _Printer, t0_ns: int | None, character: str = "hinge") -> dict[str, Any]:
    """Read the recording back, plot it and print what the hand did."""
    # loaded when it runs: importing the module stays light
    from motion_graph.behavior import load_behavior
    from motion_graph.demo.plots import plot_run
    from motion_graph.demo.recording import read_recording, recording_to_run_log
    from motion_graph.demo.runner import load_character
    from motion_graph.resources import behavior_file

    if not mcap.is_file():
        raise DemoError(f"no recording was written ({mcap})")
    rec = read_recording(mcap, t0_ns=t0_ns)
    robot, part_map = load_character(character)
    spec = load_behavior(behavior_file(behavior))
    t_from = 0.0 if t0_ns is not None else (rec.states[0][0] if rec.states else -np.inf)
    log = recording_to_run_log(rec, spec, robot, part_map, body=f"ROS {body}",
                               rate_hz=rate_hz, t_from_s=t_from)
    plot_run(log, png, joints=PLOT_JOINTS if body == "mujoco" else (),
             title=f"{spec.name} over ROS 2 ({body} body, {character} character, "
                   f"{rate_hz:g} Hz), from {mcap.name}")
    visited: list[str] = []
    for s in log.states:
        if s and (not visited or visited[-1] != s):
            visited.append(s)
    out: dict[str, Any] = {"plot": png, "states": visited}
    match = np.array([s == "match" for s in log.states])
    if match.any():
        # Once the hand has had time to reach (1.5 s into each stretch of 'match'): how close
        # it stays to its target (the wrist sampled every update_interval, clamped into reach)
        # and to the live wrist (which it follows with the sampling delay).
        settled = match & _after_entry(log.t, match, 1.5)
        hand = log.measured["right_hand"]
        to_target = np.linalg.norm(hand - log.target["right_hand"], axis=1)[settled]
        to_wrist = np.linalg.norm(hand - log.person["r_wrist"], axis=1)[settled]
        if np.isfinite(to_target).any() and np.isfinite(to_wrist).any():
            out["match_target_distance_m_median"] = float(np.nanmedian(to_target))
            out["match_wrist_distance_m_median"] = float(np.nanmedian(to_wrist))
            p.say(f"matching (from 1.5 s into 'match'): hand to its target (the sampled wrist) "
                  f"median {100 * np.nanmedian(to_target):.1f} cm; to the live wrist median "
                  f"{100 * np.nanmedian(to_wrist):.1f} cm (it follows a moving hand with the "
                  "sampling delay)")
    diag = rec.diagnostics
    if diag:
        ticks, missed = diag.get("ticks total", "?"), diag.get("missed deadlines total", "?")
        out["ticks"], out["missed_deadlines"] = ticks, missed
        p.say(f"motion node: {ticks} ticks, {missed} started late (> 1.5 periods); last "
              f"second: tick mean {diag.get('tick mean [us]', '?')} us, p99 "
              f"{diag.get('tick p99 [us]', '?')} us")
        try:
            if int(missed) > 0.05 * int(ticks):
                p.say("  (many late ticks: the machine is overloaded; person frames then "
                      "arrive late and the behaviour may see the person as lost)")
        except ValueError:
            pass
    waves = sum(1 for a, b in itertools.pairwise(visited) if (a, b) == ("wave_out", "wave_in"))
    out["wave_swings"] = waves
    dt = np.diff(log.t, append=log.t[-1]) if len(log.t) else np.zeros(0)
    out["match_s"] = float(dt[match].sum()) if match.any() else 0.0
    p.say(f"summary: {waves} wave swings, hands matched for {out['match_s']:.1f} s, "
          f"{len(visited) - 1} state changes")
    p.say(f"plot: {png}")
    p.say(f"recording: {mcap} (open it in Foxglove, or `ros2 bag info` on a ROS install)")
    return out


def _after_entry(t: np.ndarray, mask: np.ndarray, delay_s: float) -> np.ndarray:
    """Rows of ``mask`` more than ``delay_s`` after the start of their stretch."""
    out = np.zeros_like(mask)
    start = None
    for k, m in enumerate(mask):
        if m and start is None:
            start = t[k]
        elif not m:
            start = None
        out[k] = bool(m) and start is not None and t[k] - start > delay_s
    return out


def main_ros_demo(out_dir: Path, duration_s: float = 30.0, body: str = "mujoco",
                  rate_hz: float = 100.0, behavior: str = BEHAVIOR,
                  character: str = "hinge") -> int:
    """``motion-graph demo``: run the ROS demo, print what happens; return the exit code."""
    print(f"ROS 2 demo: {behavior} on the simulated {character} character, {duration_s:g} s",
          flush=True)
    try:
        run_ros_demo(out_dir, duration_s=duration_s, behavior=behavior, body=body,
                     rate_hz=rate_hz, character=character)
    except DemoError as exc:
        print(f"motion-graph demo: {exc}", file=sys.stderr)
        return 1
    print(f"done; outputs in {out_dir}/", file=sys.stderr)
    return 0
