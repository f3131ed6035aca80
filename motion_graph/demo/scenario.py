"""The two-person hand-over scenario, headless, and its picture (the README's).

Two scripted people walk up (:func:`~motion_graph.sim.person.left_visitor`,
:func:`~motion_graph.sim.person.right_visitor`); an agent, played by timed actions on the
controller as ``examples/handover_agent.py`` plays it over ROS, chooses person 2 at 6 s;
the character (``config/behaviors/handover.yaml``) waves at them with its left hand, gives
them the object in its right hand when they offer a hand, and after the agent chooses
person 1 at 15 s it turns to them and, on the agent's ``greet``, waves at them.

    python -m motion_graph.demo.scenario --out docs/images    # writes handover_two_people.png
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from motion_graph.control import BehaviorController
from motion_graph.demo.plots import _state_bands
from motion_graph.demo.runner import RunLog, load_character, run_behavior
from motion_graph.resources import behavior_file
from motion_graph.sim.person import left_visitor, right_visitor

CHOOSE_FIRST_S = 6.0
"""When the agent chooses person 2 [s]."""
CHOOSE_SECOND_S = 15.0
"""When the agent turns the character to person 1 [s]."""
GREET_SECOND_S = 16.5
"""When the agent has it wave at person 1 [s]."""


def run_scenario(duration_s: float = 22.0, rate_hz: float = 100.0) -> RunLog:
    """Run the scenario on the kinematic character; the log, ``log.people`` per person."""

    def choose(person: str) -> Callable[[BehaviorController], None]:
        return lambda c: c.choose_person(person)

    def greet(c: BehaviorController) -> None:
        c.engine.post_event("greet")

    return run_behavior(
        behavior_file("handover"),
        person=left_visitor("1"),
        people=[right_visitor("2")],
        duration_s=duration_s,
        rate_hz=rate_hz,
        actions=[(CHOOSE_FIRST_S, choose("2")), (CHOOSE_SECOND_S, choose("1")),
                 (GREET_SECOND_S, greet)],
    )


def gaze_yaw(log: RunLog) -> np.ndarray:
    """Where the character looks over the run [rad], from the measured postures.

    The heading of its gaze frame's x axis (the part map's aim axis).
    """
    robot, part_map = load_character()
    frame = part_map.part("gaze").frame
    out = np.empty(len(log.t))
    for i, q in enumerate(log.q_meas):
        R = robot.frame_pose(q, frame)[1]
        out[i] = math.atan2(R[1, 0], R[0, 0])
    return out


def plot_scenario(log: RunLog, path: str | Path) -> Path:
    """Write the picture: a top view of the people and the hands, and the run in time.

    Returns:
        The path written.
    """
    # matplotlib is heavy: loaded only to plot
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(12, 6.4))
    top = fig.add_axes((0.05, 0.1, 0.36, 0.8))
    colours = {"1": "tab:orange", "2": "tab:purple"}
    for pid, parts in log.people.items():
        body = parts["body"]
        top.plot(body[:, 0], body[:, 1], color=colours[pid], lw=1.0, ls=":",
                 label=f"person {pid} walking up")
        seen = np.where(np.isfinite(body[:, 0]))[0]
        if seen.size:
            k = seen[len(seen) // 2]
            top.plot(*body[k, :2], "o", color=colours[pid], ms=16, alpha=0.5)
            top.annotate(f"person {pid}", body[k, :2] + np.array([0.06, 0.1]),
                         color=colours[pid])
    for part, c in (("right_hand", "k"), ("left_hand", "tab:gray")):
        top.plot(log.measured[part][:, 0], log.measured[part][:, 1], color=c, lw=1.4,
                 label=f"character's {part.replace('_', ' ')}")
    i_rel = log.states.index("release") if "release" in log.states else None
    if i_rel is not None:
        top.plot(*log.measured["right_hand"][i_rel, :2], "*", color="tab:red", ms=14,
                 label=f"released, t = {log.t[i_rel]:.1f} s")
    top.plot(0.0, 0.0, "s", color="k", ms=10, label="the character")
    top.set_aspect("equal")
    top.set_xlim(-0.3, 1.6)
    top.set_ylim(-1.0, 1.0)
    top.set_xlabel("x [m] (forward)")
    top.set_ylabel("y [m] (left)")
    top.set_title("top view: who is where")
    top.legend(fontsize=7, loc="lower right")

    t = log.t
    ax = fig.add_axes((0.48, 0.56, 0.5, 0.36))
    bands = _state_bands(ax, log)
    for pid in sorted(log.people):
        w = log.people[pid]["r_wrist"]
        ax.plot(t, np.linalg.norm(log.measured["right_hand"] - w, axis=1), color=colours[pid],
                lw=1.3, label=f"right hand to person {pid}'s wrist")
    ax.set_ylabel("distance [m]")
    ax.set_ylim(0.0, 1.6)
    ax.legend(fontsize=7, loc="center right")
    ax.set_title("handover.yaml, two people, an agent's choices (kinematic character)")
    for ts, text, y in ((CHOOSE_FIRST_S, "agent: chosen_person 2", 1.45),
                        (CHOOSE_SECOND_S, "agent: chosen_person 1", 1.45),
                        (GREET_SECOND_S, "agent: event greet", 1.3)):
        ax.axvline(ts, color="k", lw=0.8, ls="--")
        ax.text(ts + 0.1, y, text, fontsize=7, rotation=0)

    ax2 = fig.add_axes((0.48, 0.1, 0.5, 0.36), sharex=ax)
    _state_bands(ax2, log)
    ax2.plot(t, np.degrees(gaze_yaw(log)), color="k", lw=1.4, label="gaze heading")
    for pid in sorted(log.people):
        h = log.people[pid]["head"]
        ax2.plot(t, np.degrees(np.arctan2(h[:, 1], h[:, 0])), color=colours[pid], lw=1.2,
                 ls=":", label=f"direction of person {pid}")
    ax2.set_ylabel("heading [deg]")
    ax2.set_ylim(-60.0, 60.0)
    ax2.set_xlabel("time [s]")
    handles = [Patch(color=c, alpha=0.35, label=s) for s, c in bands.items()]
    ax2.legend(handles=ax2.get_legend_handles_labels()[0] + handles, fontsize=6, ncol=4,
               loc="lower left")
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the scenario and write its picture."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else "")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the PNG")
    args = parser.parse_args(argv)
    log = run_scenario()
    path = plot_scenario(log, args.out / "handover_two_people.png")
    moves = [(t, a, b) for t, a, b in log.transitions]
    for t, a, b in moves:
        print(f"{t:6.2f} s  {a} -> {b}")
    print(f"wrote {path}")
    return 0 if "release" in log.states and not math.isnan(log.t[-1]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
