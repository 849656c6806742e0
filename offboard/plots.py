"""Figures in the style of the paper's Fig. 3 (one controller: states vs references, inputs,
estimates vs truth) and Fig. 4 (several controllers on the same reference).

Input is anything with the attributes of offboard.repro.continuous.Trajectory (t, position,
ref_position, euler, attitude_sp, ref_yaw, thrust, torque, sigma_X, sigma_Theta, estimates, ...).
matplotlib runs headless (Agg); nothing here opens a window.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

_AX = ("x", "y", "z")
_ANG = ("phi", "theta", "psi")
_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _limits(ax, truth: np.ndarray, margin: float = 0.5) -> None:
    """Clip the y axis to the truth's range plus a margin, so the observer's initial peaking
    (estimates of 1e3..1e9 in the first milliseconds) does not flatten the plot."""
    lo, hi = np.nanmin(truth), np.nanmax(truth)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return
    span = max(hi - lo, 1e-3)
    ax.set_ylim(lo - margin * span, hi + margin * span)


def _est(traj, key: str, cols: Sequence[int]) -> np.ndarray | None:
    v = getattr(traj, "estimates", {}).get(key)
    if v is None or v.ndim != 2 or v.shape[1] <= max(cols):
        return None
    return v[:, list(cols)]


class _Window:
    """A view of a trajectory restricted to t <= t_max (the paper enlarges the start of each
    Fig. 3 panel to show the observer's peaking)."""

    def __init__(self, traj, t_max: float) -> None:
        m = traj.t <= t_max + 1e-12
        for k, v in vars(traj).items():
            if isinstance(v, np.ndarray) and v.shape[:1] == traj.t.shape:
                v = v[m]
            setattr(self, k, v)
        self.estimates = {k: v[m] for k, v in getattr(traj, "estimates", {}).items()}


def _save(plt, fig, path: str | Path) -> Path:
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def fig3(traj, path: str | Path, title: str = "", t_max: float | None = None) -> Path:
    """Nine panels like the paper's Fig. 3 (a)-(i) for one run; saves a PNG and returns its
    path. Solid: truth / states; dashed: references or estimates. t_max: plot only t <= t_max
    (the enlarged start of the paper's figure)."""
    plt = _pyplot()
    if t_max is not None:
        traj = _Window(traj, t_max)
    t = traj.t
    fig, axs = plt.subplots(3, 3, figsize=(15, 10), sharex=True)
    a = axs.ravel()

    def pair(ax, truth, other, names, other_style="--", label_other="ref"):
        for i in range(truth.shape[1]):
            ax.plot(t, truth[:, i], color=_COLORS[i], lw=1.2, label=names[i])
            if other is not None:
                ax.plot(t, other[:, i], color="k", ls=other_style, lw=0.8,
                        label=label_other if i == 0 else None)
        _limits(ax, truth if other is None else np.concatenate([truth, other[len(t) // 50:]]))
        ax.legend(fontsize=7, loc="upper right")

    pair(a[0], traj.position, traj.ref_position, ["x1", "y1", "z1"])
    a[0].set_title("(a) position vs reference (m)")
    ref_att = np.column_stack([traj.attitude_sp[:, 0], traj.attitude_sp[:, 1], traj.ref_yaw])
    pair(a[1], traj.euler, ref_att, ["phi1", "theta1", "psi1"], label_other="phi_v, theta_v, psi_r")
    a[1].set_title("(b) attitude vs phi_v, theta_v, psi_r (rad)")
    ax2 = a[2]
    ax2.plot(t, traj.thrust, color="k", lw=1.2, label="u1 (N)")
    _limits(ax2, traj.thrust[len(t) // 50:])
    tw = ax2.twinx()
    for i in range(3):
        tw.plot(t, traj.torque[:, i], color=_COLORS[i], lw=0.8, label=f"u{i + 2} (N m)")
    _limits(tw, traj.torque[len(t) // 50:])
    ax2.legend(fontsize=7, loc="upper left")
    tw.legend(fontsize=7, loc="upper right")
    a[2].set_title("(c) inputs u1 (left), u2..u4 (right)")
    pair(a[3], traj.position, _est(traj, "X_hat", (0, 2, 4)), ["x1", "y1", "z1"],
         label_other="estimate")
    a[3].set_title("(d) x1, y1, z1 and estimates (m)")
    pair(a[4], traj.velocity, _est(traj, "X_hat", (1, 3, 5)), ["x2", "y2", "z2"],
         label_other="estimate")
    a[4].set_title("(e) x2, y2, z2 and estimates (m/s)")
    pair(a[5], traj.sigma_X, _est(traj, "sigma_X", (0, 1, 2)), ["sx", "sy", "sz"],
         label_other="estimate")
    a[5].set_title("(f) sigma_X and estimate (m/s^2)")
    pair(a[6], traj.euler, _est(traj, "Theta_hat", (0, 2, 4)), list(_ANG), label_other="estimate")
    a[6].set_title("(g) phi1, theta1, psi1 and estimates (rad)")
    rates = getattr(traj, "euler_rates", None)
    if rates is not None:
        pair(a[7], rates, _est(traj, "Theta_hat", (1, 3, 5)), ["phi2", "theta2", "psi2"],
             label_other="estimate")
    a[7].set_title("(h) phi2, theta2, psi2 and estimates (rad/s)")
    pair(a[8], traj.sigma_Theta, _est(traj, "sigma_Theta", (0, 1, 2)),
         ["s_phi", "s_theta", "s_psi"], label_other="estimate")
    a[8].set_title("(i) sigma_Theta and estimate (rad/s^2)")
    for ax in axs[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title or f"Fig. 3 style: {traj.name}")
    return _save(plt, fig, path)


def fig4(trajs: Sequence, path: str | Path, title: str = "") -> Path:
    """Like the paper's Fig. 4: x, y, z and psi of several controllers against the reference
    (dashed black). A diverged run is drawn up to where it stopped."""
    plt = _pyplot()
    fig, axs = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    ref = trajs[0]
    for i in range(3):
        axs[i].plot(ref.t, ref.ref_position[:, i], "k--", lw=1.0, label="reference")
        axs[i].set_ylabel(f"{_AX[i]} (m)")
    axs[3].plot(ref.t, ref.ref_yaw, "k--", lw=1.0, label="reference")
    axs[3].set_ylabel("psi (rad)")
    for j, tr in enumerate(trajs):
        lab = tr.name + (" (diverged)" if getattr(tr, "diverged", False) else "")
        for i in range(3):
            axs[i].plot(tr.t, tr.position[:, i], color=_COLORS[j % 4], lw=1.2, label=lab)
        axs[3].plot(tr.t, tr.euler[:, 2], color=_COLORS[j % 4], lw=1.2, label=lab)
    span = np.ptp(ref.ref_position, axis=0)
    for i in range(3):
        lo, hi = ref.ref_position[:, i].min(), ref.ref_position[:, i].max()
        m = max(span[i], 1.0)
        axs[i].set_ylim(lo - 0.6 * m, hi + 0.6 * m)
    axs[3].set_ylim(-1.0, 1.0)
    axs[0].legend(fontsize=8, loc="upper right")
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(title or "Fig. 4 style: controllers compared")
    return _save(plt, fig, path)


def step_plot(curves: dict[str, tuple[np.ndarray, np.ndarray]], path: str | Path,
              title: str = "") -> Path:
    """Step responses: name -> (t s, normalized response); unit target drawn dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for j, (name, (t, y)) in enumerate(curves.items()):
        style = "k:" if name.startswith("ideal") else None
        if style:
            ax.plot(t, y, style, lw=1.5, label=name)
        else:
            ax.plot(t, y, color=_COLORS[j % len(_COLORS)], lw=1.2, label=name)
    ax.axhline(1.0, color="k", ls="--", lw=0.8)
    for b in (0.98, 1.02):
        ax.axhline(b, color="grey", ls=":", lw=0.6)
    ax.set_ylim(-0.2, 1.4)
    ax.set_xlim(0.0, min(3.0, max(float(t[-1]) for t, _ in curves.values())))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("normalized response")
    ax.legend(fontsize=8)
    ax.set_title(title or "step response")
    return _save(plt, fig, path)


def shadow_figure(data: dict, path: str | Path, title: str = "") -> Path:
    """A shadow flight (offboard.app.shadow): the tracking PX4 flew, and the shadow's commands
    beside PX4's: collective thrust (shadow; PX4's motors and its setpoint), the body-rate
    setpoints p, q, r (shadow; PX4's mc_att_control), the torques (shadow; PX4's motors), the
    roll/pitch attitude setpoints (shadow's phi_v, theta_v of (12); PX4's), and the shadow's
    sigma_X.
    `data`: read_log() of its flight.csv; the tracking window only."""
    plt = _pyplot()
    sel = data["phase"] == "tracking" if "phase" in data else np.asarray(data["t"]) >= 0
    t = data["t"][sel]
    fig, axs = plt.subplots(4, 2, figsize=(13, 11.5), sharex=True)
    a = axs[0, 0]
    for i, k in enumerate(_AX):
        a.plot(t, data[k][sel] - data[k + "r"][sel], color=_COLORS[i], lw=1.0, label=f"e_{k}")
    a.set_title("(a) tracking error of the flight PX4 flew (m)")
    a.legend(fontsize=7, ncol=3)
    a = axs[0, 1]
    a.plot(t, data["px4_thrust"][sel], color="k", lw=1.0, label="PX4 applied (motors)")
    a.plot(t, data["px4_thrust_sp"][sel], color="grey", ls=":", lw=1.0, label="PX4 setpoint")
    a.plot(t, data["sh_thrust"][sel], color="tab:red", lw=1.0, label="shadow")
    _limits(a, np.concatenate([data["px4_thrust"][sel], data["sh_thrust"][sel]]), 0.2)
    a.set_title("(b) collective thrust u1 (N)")
    a.legend(fontsize=7)
    for j, (k, name) in enumerate((("p", "roll"), ("q", "pitch"), ("r", "yaw"))):
        a = axs.ravel()[2 + j]
        a.plot(t, data[f"px4_{k}_sp"][sel], color="k", lw=0.9, label="PX4 setpoint")
        a.plot(t, data[f"sh_{k}_sp"][sel], color="tab:red", lw=0.9, label="shadow")
        a.set_title(f"({'cde'[j]}) {name}-rate setpoint {k} (rad/s)")
        a.legend(fontsize=7)
    a = axs[2, 1]
    for i, k in enumerate(("tau_x", "tau_y", "tau_z")):
        a.plot(t, data["px4_" + k][sel], color=_COLORS[i], lw=0.9, label=f"PX4 {k}")
        a.plot(t, data["sh_" + k][sel], color=_COLORS[i], ls="--", lw=0.9, label=f"shadow {k}")
    a.set_title("(f) torques (N m): PX4 applied solid, shadow dashed")
    a.legend(fontsize=7, ncol=3)
    a = axs[3, 0]
    for i, (k, s) in enumerate((("phi", "phi_v"), ("theta", "theta_v"))):
        a.plot(t, data[f"px4_{k}_sp"][sel], color=_COLORS[i], lw=0.9, label=f"PX4 {k}_sp")
        a.plot(t, data[f"sh_{s}"][sel], color=_COLORS[i], ls="--", lw=0.9, label=f"shadow {s}")
    a.set_title("(g) attitude setpoints (rad): PX4 solid, shadow dashed")
    a.legend(fontsize=7, ncol=2)
    a = axs[3, 1]
    for i, k in enumerate(_AX):
        a.plot(t, data[f"sh_sigma_{k}"][sel], color=_COLORS[i], lw=0.9, label=f"sigma_{k}")
    a.set_title("(h) shadow sigma_X (m/s^2): bounded, not wound up")
    a.legend(fontsize=7, ncol=3)
    for a in axs.ravel():
        a.grid(alpha=0.3)
    for a in axs[-1]:
        a.set_xlabel("mission time (s)")
    fig.suptitle(title or "shadow flight: the shadow's commands beside PX4's")
    return _save(plt, fig, path)
