"""Draw a mission's reference (for `offboard missions FILE --plot out.png`): the horizontal path
(north up, east right), x / y / z / yaw against time with the segment boundaries, and the
reference speed and acceleration magnitudes, so a mission can be checked before it is flown."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from offboard.mission.sequencer import Mission


def sample_mission(m: Mission, dt: float = 0.02) -> dict[str, np.ndarray]:
    """t (s), position / velocity / acceleration (n, 3) and yaw (n,) every dt over the mission."""
    t = np.arange(0.0, m.duration + 0.5 * dt, dt)
    refs = [m.reference(min(ti, m.duration - 1e-9)) for ti in t]
    return {"t": t,
            "position": np.array([r.position for r in refs]),
            "velocity": np.array([r.velocity for r in refs]),
            "acceleration": np.array([r.acceleration for r in refs]),
            "yaw": np.array([r.yaw for r in refs])}


def plot_mission(m: Mission, path: str | Path, dt: float = 0.02) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = sample_mission(m, dt)
    t, p = s["t"], s["position"]
    fig = plt.figure(figsize=(12, 7), constrained_layout=True)
    grid = fig.add_gridspec(3, 2)
    ax = fig.add_subplot(grid[:, 0])
    ax.plot(p[:, 1], p[:, 0], lw=1.2)
    ax.plot(p[0, 1], p[0, 0], "go", label="start")
    ax.plot(p[-1, 1], p[-1, 0], "rs", label="end")
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best")
    ax.set_title(f"{m.name} ({m.frame}, {m.joins} joins)")
    axp = fig.add_subplot(grid[0, 1])
    for i, lbl in enumerate(("x", "y", "z")):
        axp.plot(t, p[:, i], label=lbl)
    axp.set_ylabel("position [m] (NED)")
    axp.legend(loc="best", ncol=3)
    axy = fig.add_subplot(grid[1, 1], sharex=axp)
    axy.plot(t, s["yaw"], color="tab:purple")
    axy.set_ylabel("yaw [rad]")
    axv = fig.add_subplot(grid[2, 1], sharex=axp)
    axv.plot(t, np.linalg.norm(s["velocity"], axis=1), label="|v| [m/s]")
    axv.plot(t, np.linalg.norm(s["acceleration"], axis=1), label="|a| [m/s^2]")
    axv.set_xlabel("mission time [s]")
    axv.legend(loc="best")
    for a in (axp, axy, axv):
        for seg in m.segments[1:]:
            a.axvline(seg.t_start, color="0.7", lw=0.8, ls="--")
        a.grid(True, alpha=0.3)
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
