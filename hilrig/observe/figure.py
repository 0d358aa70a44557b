"""Run figures in the layout of the paper's Fig. 3/4: output vs reference, then input."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from hilrig.observe.trace import Trace


def plot_run(trace: Trace, path: str | Path, title: str = "") -> None:
    t = trace["t"]
    # A Figure of its own, not pyplot's: no global figure state, no backend to pick, and
    # 0.2 s less to import (0.76 s against 0.94 s here), in every `hilrig run`.
    fig = Figure(figsize=(8, 7.5))
    ax_y, ax_e, ax_u = fig.subplots(3, 1, sharex=True, height_ratios=[3, 1.5, 2])
    ax_y.plot(t, trace["ref_angle"], "r--", lw=1.2, label="reference $\\varphi_d$")
    ax_y.plot(t, trace["true_angle"], "b-", lw=1.0, label="yaw angle $\\varphi$")
    ax_y.set_ylabel("yaw angle (deg)")
    ax_y.legend(loc="lower right")
    ax_y.grid(True, alpha=0.3)
    ax_e.plot(t, trace["true_angle"] - trace["ref_angle"], "k-", lw=0.8)
    ax_e.set_ylabel("error (deg)")
    ax_e.grid(True, alpha=0.3)
    ax_u.plot(t, trace["command"], "g-", lw=0.8, label="command $\\theta_r$")
    ax_u.set_ylabel("tail-rotor pitch (deg)")
    ax_u.set_xlabel("time (s)")
    ax_u.grid(True, alpha=0.3)
    if title:
        ax_y.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
