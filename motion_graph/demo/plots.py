"""Plots of a run, written as PNG files (this machine has no screen)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from motion_graph.demo.runner import RunLog

AXES = ("x", "y", "z")
_STATE_COLOURS = (
    "#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
    "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac",
)


def _state_bands(ax: object, log: RunLog) -> dict[str, str]:
    """Shade the background of ``ax`` by state; return state -> colour."""
    colours: dict[str, str] = {}
    if not log.states:
        return colours
    start = 0
    for i in range(1, len(log.states) + 1):
        if i == len(log.states) or log.states[i] != log.states[start]:
            name = log.states[start]
            c = colours.setdefault(name, _STATE_COLOURS[len(colours) % len(_STATE_COLOURS)])
            t1 = log.t[i] if i < len(log.t) else log.t[-1]
            ax.axvspan(log.t[start], t1, color=c, alpha=0.18, lw=0)  # type: ignore[attr-defined]
            start = i
    return colours


def plot_run(
    log: RunLog,
    path: str | Path,
    part: str = "right_hand",
    joints: Sequence[str] = (),
    title: str | None = None,
) -> Path:
    """Write a PNG: a part's position against its target, the tracking error and the states.

    Args:
        log: The run.
        path: Output PNG path (folders are created).
        part: Body part to plot.
        joints: Joints whose commanded and measured angles to plot too.
        title: Figure title (default: behaviour and body).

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
    rows = 3 + (1 if joints else 0)
    fig, axs = plt.subplots(rows, 1, figsize=(11, 2.6 * rows + 0.6), sharex=True)
    t = log.t
    ax = axs[0]
    colours = _state_bands(ax, log)
    for k, c in enumerate(("tab:red", "tab:green", "tab:blue")):
        ax.plot(t, log.measured[part][:, k], color=c, lw=1.6, label=f"{part} {AXES[k]}")
        ax.plot(t, log.target[part][:, k], color=c, lw=1.0, ls=":", label=f"target {AXES[k]}")
        ax.plot(t, log.desired[part][:, k], color=c, lw=0.8, ls="--", alpha=0.7)
    ax.set_ylabel("position [m]")
    ax.legend(ncol=6, fontsize=7, loc="upper left")
    ax.set_title(title or f"{log.behavior} on {log.body} body ({log.rate_hz:.0f} Hz)")

    ax = axs[1]
    _state_bands(ax, log)
    err = np.linalg.norm(log.measured[part] - log.target[part], axis=1) * 100.0
    ax.plot(t, err, color="k", lw=1.2, label=f"|{part} - target|")
    ax.set_ylabel("distance [cm]")
    ax.legend(fontsize=7, loc="upper left")

    ax = axs[2]
    _state_bands(ax, log)
    for name, arr in log.person.items():
        if np.isfinite(arr).any():
            ax.plot(t, arr[:, 2], lw=1.0, label=f"person {name} z")
    ax.plot(t, log.measured[part][:, 2], color="k", lw=1.4, label=f"{part} z")
    for pname, arr in log.params.items():
        ax2 = ax.twinx()
        ax2.plot(t, arr, color="tab:purple", lw=1.0, ls="-.", label=pname)
        ax2.set_ylabel(pname, color="tab:purple")
        break
    ax.set_ylabel("height [m]")
    ax.legend(fontsize=7, loc="upper left")
    handles = [Patch(color=c, alpha=0.35, label=s) for s, c in colours.items()]
    ax.legend(handles=handles + ax.get_legend_handles_labels()[0], fontsize=7,
              loc="lower left", ncol=4)

    if joints:
        ax = axs[3]
        _state_bands(ax, log)
        for j, c in zip(joints, ("tab:red", "tab:green", "tab:blue", "tab:orange"), strict=False):
            cmd, meas = log.joint_angles(j)
            ax.plot(t, cmd, color=c, lw=0.9, ls="--", label=f"{j} commanded")
            ax.plot(t, meas, color=c, lw=1.4, label=f"{j} measured")
        ax.set_ylabel("angle [rad]")
        ax.legend(ncol=4, fontsize=7, loc="upper left")
    axs[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_mood_sweep(
    moods: Sequence[float], heights_m: Sequence[float], path: str | Path
) -> Path:
    """Write a PNG of the wave height against mood."""
    # matplotlib is heavy: loaded only to plot
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(moods, heights_m, "o-")
    ax.set_xlabel("mood")
    ax.set_ylabel("highest hand point while waving [m]")
    ax.set_title("wave: height blends with mood")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
