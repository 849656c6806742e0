"""A flight's results for people: the paper's Table 2 RMSe layout with the paper's values
beside ours, the loop timing against its targets, Fig. 6 style plots, and the flight
controller's ULog beside flight.csv. Used by `offboard report`, fly, demo, compare and simulate.

RMSe (Section 5's definition, offboard.metrics.rmse) over the tracking window: rows whose
phase column is "tracking" (offboard active, mission time 0..duration); logs without a phase
column (offline simulation) use every row with t >= 0. The paper's Table 2 is from its hardware
flight (gusts averaging 3.2 m/s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from offboard.rotation import wrap_angles

#: Table 2 of the paper (hardware flight, hold/circle/hold), RMSe per axis and total.
PAPER_TABLE2 = {
    "ehgo-rls-di": {"x": 0.1664, "y": 0.1497, "z": 0.1399, "psi": 0.0215, "total": 0.4776},
    "ehgo-fl": {"x": 0.2999, "y": 0.2130, "z": 0.2198, "psi": 0.0387, "total": 0.7714},
}
AXES = ("x", "y", "z", "psi", "total")


def tracking_window(data: dict) -> np.ndarray:
    """Boolean mask of the rows inside the RMSe window."""
    if "phase" in data and data["phase"].dtype.kind in "US":
        return data["phase"] == "tracking"
    return np.asarray(data["t"]) >= 0


def log_rmse(data: dict) -> dict[str, float] | None:
    from offboard.metrics import rmse

    sel = tracking_window(data)
    if not np.any(sel):
        return None
    return {k: float(v) for k, v in rmse({k: v[sel] for k, v in data.items()}).items()}


def timing_from_log(data: dict) -> dict:
    """Loop timing summary from the per-cycle columns of an app log (empty if absent)."""
    from offboard.app.runtime import TimingStats

    if "period_ms" not in data:
        return {}
    ts = TimingStats()
    per = data["period_ms"] * 1e-3
    ts.period = [p for p in per[1:] if np.isfinite(p) and p > 0]
    ts.compute = list(data["compute_ms"] * 1e-3)
    ts.latency = list(data["latency_ms"] * 1e-3)
    return ts.summary()


def _console():
    from rich.console import Console

    return Console()


def print_rmse_table(rmse: dict | None, title: str = "RMSe", paper_key: str | None = None,
                     console=None) -> None:
    """Our per-axis RMSe (m, rad) beside the paper's Table 2 hardware values."""
    from rich.table import Table

    con = console or _console()
    if rmse is None:
        con.print(f"[yellow]{title}: no tracking data[/]")
        return
    t = Table(title=title)
    t.add_column("RMSe", justify="left")
    t.add_column("ours", justify="right")
    keys = [paper_key] if paper_key else list(PAPER_TABLE2)
    for k in keys:
        t.add_column(f"paper {k}", justify="right", style="dim")
    for ax in AXES:
        unit = "rad" if ax == "psi" else "m" if ax != "total" else ""
        t.add_row(f"{ax} {unit}".strip(), f"{rmse[ax]:.4f}",
                  *(f"{PAPER_TABLE2[k][ax]:.4f}" for k in keys))
    con.print(t)


def _rate(timing: dict) -> str:
    """The achieved loop rate: the loop runs once per usable ATTITUDE sample, so this is the
    rate the autopilot really streams (PX4 SITL: ~190-220 Hz when asked for 250)."""
    if timing.get("rate_hz"):
        return f"{timing['rate_hz']:.0f} Hz"
    m = timing.get("period_mean_ms") or 0.0  # a timing dict written before rate_hz existed
    return f"{1e3 / m:.0f} Hz" if m > 0 else "? Hz"


def print_timing(timing: dict, console=None) -> None:
    if not timing:
        return
    con = console or _console()
    ok = (timing["period_err_p99_ms"] <= 0.5 and timing["latency_p99_ms"] <= 1.5
          and timing["overruns"] == 0)
    mark = "[green]within targets[/]" if ok else "[yellow]outside targets[/]"
    con.print(
        f"loop: {timing['cycles']} cycles at {_rate(timing)}, period "
        f"{timing['period_mean_ms']:.3f} ms mean, "
        f"|period-4ms| p50/p99/max {timing['period_err_p50_ms']:.3f}/"
        f"{timing['period_err_p99_ms']:.3f}/{timing['period_err_max_ms']:.3f} ms, "
        f"cycles > 8 ms: {timing['overruns']}, telemetry->setpoint latency p50/p99 "
        f"{timing['latency_p50_ms']:.3f}/{timing['latency_p99_ms']:.3f} ms "
        f"(targets p99 <= 0.5 / 1.5 ms, 0 overruns): {mark}")


def plot_flight(data: dict, path: str | Path, title: str = "") -> Path:
    """Fig. 6 style: x, y, z vs reference, tracking errors, inputs, loop timing (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sel = tracking_window(data)
    t = data["t"][sel]
    fig, ax = plt.subplots(3, 2, figsize=(12, 8.5), sharex=True)
    for i, (k, lab) in enumerate((("x", "x (north)"), ("y", "y (east)"), ("z", "z (down)"))):
        a = ax[i, 0]
        a.plot(t, data[k + "r"][sel], "k--", lw=1.2, label="reference")
        a.plot(t, data[k][sel], "C0", lw=1.0, label="measured")
        a.set_ylabel(f"{lab} [m]")
        a.grid(alpha=0.3)
    ax[0, 0].legend(loc="upper right", fontsize=8)
    a = ax[0, 1]
    for k, c in (("x", "C0"), ("y", "C1"), ("z", "C2")):
        a.plot(t, data[k][sel] - data[k + "r"][sel], c, lw=0.9, label=f"e_{k}")
    epsi = wrap_angles(data["psi"][sel] - data["psir"][sel])
    a.plot(t, epsi, "C3", lw=0.9, label="e_psi [rad]")
    a.set_ylabel("error [m, rad]")
    a.legend(fontsize=8, ncol=4)
    a.grid(alpha=0.3)
    a = ax[1, 1]
    a.plot(t, data["thrust"][sel], "C0", lw=0.9)
    a.set_ylabel("thrust u1 [N]", color="C0")
    b = a.twinx()
    for k, c in (("tau_x", "C1"), ("tau_y", "C2"), ("tau_z", "C3")):
        b.plot(t, data[k][sel], c, lw=0.7, label=k)
    b.set_ylabel("torque [N m]")
    b.legend(fontsize=8, ncol=3, loc="upper right")
    a.grid(alpha=0.3)
    a = ax[2, 1]
    if "period_ms" in data:
        a.plot(t, data["period_ms"][sel], "C0", lw=0.6, label="period")
        a.plot(t, data["latency_ms"][sel], "C1", lw=0.6, label="telemetry->setpoint")
        a.axhline(4.0, color="k", lw=0.6, ls=":")
        a.set_ylabel("loop [ms]")
        a.legend(fontsize=8)
    else:
        a.text(0.5, 0.5, "no loop timing (offline log)", ha="center", transform=a.transAxes)
    a.grid(alpha=0.3)
    for a in ax[2]:
        a.set_xlabel("mission time [s]")
    r = log_rmse(data)
    if r:
        title = (title + "  " if title else "") + "RMSe x {x:.3f} y {y:.3f} z {z:.3f} " \
            "psi {psi:.3f} total {total:.3f}".format(**r)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def flight_controller_log(csv_path: Path, data: dict) -> dict | None:
    """The flight controller's ULog of this run (offboard.app.link.fc_log.run_dir_ulog), read:
    {"path", "complete", "ground_truth": ground_truth_rmse "gt" or None, "describe": one
    line}. None when the run has no ULog."""
    from offboard.app.link.fc_log import run_dir_ulog
    from offboard.ulog import ground_truth_rmse, ulog_complete

    u = run_dir_ulog(csv_path.parent)
    if u is None:
        return None
    complete = ulog_complete(u)
    gt = None
    if complete:
        try:  # SITL logs have ground truth; a real vehicle's have none
            gt = ground_truth_rmse(data, u)["gt"]
        except (KeyError, ValueError, IndexError):
            gt = None
    line = f"flight controller log: {u} ({'complete' if complete else 'INCOMPLETE'})"
    if gt is not None:
        line += ("; ground truth RMSe " + " ".join(f"{k} {v:.4f}" for k, v in gt.items()))
    return {"path": str(u), "complete": complete, "ground_truth": gt, "describe": line}
