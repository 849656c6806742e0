"""PX4 ULog (real PX4 SITL) against our flight log: tracking error against ground truth.

Clocks. ULog timestamps are PX4 boot time in us (hrt). The app's flight.csv column t_vehicle is
ATTITUDE.time_boot_ms / 1e3 of the row's attitude sample, and x, y, z come from the newest
LOCAL_POSITION_NED, whose time_boot_ms is vehicle_local_position.timestamp / 1000 (PX4's
mavlink stream). So a logged row must equal (float32-exactly) the ULog vehicle_local_position
sample at or shortly before t_vehicle: `alignment()` checks that by zero-order-hold lookup over
a range of small lags (position is published at 125 Hz, attitude at 250 Hz, and the newest
position at send time may be 0-2 samples older than the attitude). Measured on PX4 SITL (SIH),
hovering at 3 m: every logged row equals a ULog sample (float32-exact), 97.6 % of them the one
at or before t_vehicle and the rest the neighbouring one (4 ms off either way): max 2.4 mm.

Frames (checked standing on the ground after "Ready for takeoff!", and hovering).
vehicle_local_position_groundtruth is NOT in the EKF's local frame. SIH publishes it relative
to its own fixed origin (SIH_LOC_LAT0, SIH_LOC_LON0, SIH_LOC_H0), where it also spawns the
vehicle (ground truth on the ground: 0, 0, ~0). The EKF's origin (vehicle_local_position
ref_lat/ref_lon/ref_alt) is its first GNSS fix, which is noisy: on three starts it was (0.02,
-0.19, 0.18), (0.37, 0.02, 0.06) and (0.18, -0.12, 0.35) m away from SIH's origin (N, E, D),
different every time. `ekf_origin_in_gt_frame` computes that offset exactly from the two
reference points (azimuthal equidistant projection, as PX4 projects, R = 6371 km) and
`gt_in_ekf_frame` moves ground truth into the EKF frame with it. Neither frame makes estimate -
truth vanish: the EKF follows the GNSS noise, which wanders: standing on the ground for 5 s
after "Ready", the mean was (-0.18, 0.00, +0.35) m in SIH's frame and (+0.18, 0.01, +0.41) m in
the EKF frame on one start, (-0.12, 0.04, -0.32) and (+0.06, -0.08, +0.02) m on another; in a 3
m hover its rms was (0.04, 0.18, 0.07) m with 0.2-0.3 m excursions (see DESIGN.md).

Which ground-truth error is fair. Missions are relative: the app anchors the reference at
the EKF position where tracking starts. So the primary figure, "gt", expresses ground truth
relative to where the vehicle truly was at that moment: ground truth plus the (constant)
estimate - truth offset at tracking start (mean over the first `start_window` s, a time over
which the EKF barely moves). It is the true deviation from the mission as the user meant it,
including the EKF's drift during the window (the vehicle really went there). Reported beside
it, so nobody has to take this choice on trust:
  "gt_geodetic" ground truth moved into the EKF frame via the two origins: true error against
                the reference read as absolute coordinates (adds the GNSS error at start);
  "gt_raw"      ground truth in SIH's frame vs the reference (mixes in the origin offset);
  "estimate"    the logged estimate vs reference, what the app itself reports.
All use the paper's RMSe (offboard.metrics.rmse) over rows with phase == "tracking", yaw from
vehicle_attitude_groundtruth (heading needs no origin shift). Ground truth is linearly
interpolated at t_vehicle on its timestamp_sample (logged at 50 Hz position, 100 Hz attitude).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from offboard.log import read_log
from offboard.metrics import AXES, rmse
from offboard.rotation import wrap_angles

EARTH_RADIUS = 6371000.0  # m, the radius PX4's map projection uses
LPOS = "vehicle_local_position"
LPOS_GT = "vehicle_local_position_groundtruth"
ATT_GT = "vehicle_attitude_groundtruth"

#: PX4 parameters that matter to us: the SIH airframe, offboard-loss behaviour, takeoff,
#: rate limits, logging and identity
RELEVANT_PARAMS: tuple[str, ...] = (
    "SYS_AUTOSTART", "MAV_SYS_ID",
    "SIH_MASS", "SIH_IXX", "SIH_IYY", "SIH_IZZ", "SIH_T_MAX", "SIH_Q_MAX", "SIH_L_ROLL",
    "SIH_L_PITCH", "SIH_KDV", "SIH_KDW", "SIH_T_TAU",
    "SIH_LOC_LAT0", "SIH_LOC_LON0", "SIH_LOC_H0",
    "COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_DL_LOSS_T", "NAV_DLL_ACT",
    "MIS_TAKEOFF_ALT", "MPC_THR_HOVER",
    "MC_ROLLRATE_MAX", "MC_PITCHRATE_MAX", "MC_YAWRATE_MAX",
    "IMU_INTEG_RATE", "EKF2_HGT_REF", "EKF2_GPS_CTRL", "SDLOG_MODE", "SYS_FAILURE_EN",
    "EKF2_GYR_NOISE", "EKF2_ACC_NOISE", "EKF2_MAG_NOISE",
)


def load(path: str | Path, topics: Sequence[str] | None = None):
    """pyulog.ULog of path, unpacking only `topics` (None: all; unpacking all is slow)."""
    from pyulog import ULog

    return ULog(str(path), list(topics) if topics is not None else None)


def ulog_complete(path: str | Path) -> bool:
    """The ULog parses to its end with no corruption (PX4 closed it cleanly). Only a tiny topic
    is unpacked, so this costs a file scan, not a full parse."""
    try:
        return not load(path, ["vehicle_status"]).file_corruption
    except Exception:  # pyulog raises assorted errors on a truncated header
        return False


def topic(ulog, name: str, multi_id: int = 0) -> dict[str, np.ndarray]:
    """One topic's fields as arrays, plus t (timestamp, s) and t_sample (timestamp_sample, s,
    when the topic has it). Raises KeyError naming the topic if it is not logged."""
    for d in ulog.data_list:
        if d.name == name and d.multi_id == multi_id:
            out = {k: np.asarray(v) for k, v in d.data.items()}
            out["t"] = out["timestamp"].astype(float) * 1e-6
            if "timestamp_sample" in out:
                out["t_sample"] = out["timestamp_sample"].astype(float) * 1e-6
            return out
    raise KeyError(f"topic {name!r} not in the ULog")


def ulog_params(path: str | Path, names: Iterable[str] | None = RELEVANT_PARAMS,
                final: bool = False) -> dict[str, float | int]:
    """PX4 parameters from a ULog: at logging start (initial_parameters), or with final=True
    as last set during the log (changed_parameters applied in order). names None: all.
    Names missing from the log are left out."""
    u = load(path, [])
    params = dict(u.initial_parameters)
    if final:
        for _t, name, value in u.changed_parameters:
            params[name] = value
    if names is None:
        return params
    return {n: params[n] for n in names if n in params}


def _zoh(t_src: np.ndarray, values: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order hold: the last sample at or before each t (NaN before the first) and its
    index."""
    i = np.searchsorted(t_src, t, side="right") - 1
    ok = i >= 0
    out = np.full((len(t),) + values.shape[1:], np.nan)
    out[ok] = values[i[ok]]
    return out, i


def _interp(t_src: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Linear interpolation per column, NaN outside the source's time span."""
    out = np.column_stack([np.interp(t, t_src, values[:, k]) for k in range(values.shape[1])])
    out[(t < t_src[0]) | (t > t_src[-1])] = np.nan
    return out


def _xyz(d: dict[str, np.ndarray]) -> np.ndarray:
    return np.column_stack([d["x"], d["y"], d["z"]]).astype(float)


def project(lat0: np.ndarray, lon0: np.ndarray, lat: np.ndarray, lon: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """North, east (m) of (lat, lon) from the reference (lat0, lon0), degrees in: azimuthal
    equidistant projection on a sphere of EARTH_RADIUS, the projection PX4 uses for its
    local frames."""
    p0, l0, p, la = (np.radians(np.asarray(a, dtype=float)) for a in (lat0, lon0, lat, lon))
    dl = la - l0
    cos_c = np.clip(np.sin(p0) * np.sin(p) + np.cos(p0) * np.cos(p) * np.cos(dl), -1.0, 1.0)
    c = np.arccos(cos_c)
    k = np.where(c > 0, c / np.where(np.sin(c) > 0, np.sin(c), 1.0), 1.0)
    north = k * (np.cos(p0) * np.sin(p) - np.sin(p0) * np.cos(p) * np.cos(dl)) * EARTH_RADIUS
    east = k * np.cos(p) * np.sin(dl) * EARTH_RADIUS
    return north, east


def ekf_origin_in_gt_frame(ulog, t: np.ndarray) -> np.ndarray:
    """(len(t), 3) position (NED m) of the EKF's local origin in SIH's ground-truth frame at
    times t (s; the EKF's origin as last published before t, so an origin reset is followed).
    NaN where the EKF had no origin yet."""
    ekf, gt = topic(ulog, LPOS), topic(ulog, LPOS_GT)
    ref_e = np.column_stack([ekf["ref_lat"], ekf["ref_lon"], ekf["ref_alt"]]).astype(float)
    ref_g = np.column_stack([gt["ref_lat"], gt["ref_lon"], gt["ref_alt"]]).astype(float)
    re, _ = _zoh(ekf["t"], ref_e, t)
    rg, _ = _zoh(gt["t"], ref_g, t)
    rg[np.isnan(rg[:, 0])] = ref_g[0]  # GT's origin is a fixed parameter: valid before its 1st
    north, east = project(rg[:, 0], rg[:, 1], re[:, 0], re[:, 1])
    return np.column_stack([north, east, -(re[:, 2] - rg[:, 2])])


def gt_in_ekf_frame(ulog, t: np.ndarray, use_sample_time: bool = True) -> np.ndarray:
    """Ground-truth position (NED m) at times t (s), moved into the EKF's local frame."""
    gt = topic(ulog, LPOS_GT)
    tg = gt["t_sample"] if use_sample_time else gt["t"]
    return _interp(tg, _xyz(gt), t) - ekf_origin_in_gt_frame(ulog, t)


def gt_yaw(ulog, t: np.ndarray) -> np.ndarray:
    """Ground-truth yaw (rad, ZYX) at times t (s), from vehicle_attitude_groundtruth."""
    a = topic(ulog, ATT_GT)
    q0, q1, q2, q3 = (a[f"q[{i}]"].astype(float) for i in range(4))
    psi = np.unwrap(np.arctan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 * q2 + q3 * q3)))
    out = np.interp(t, a["t_sample"], psi)
    out[(t < a["t_sample"][0]) | (t > a["t_sample"][-1])] = np.nan
    return wrap_angles(out)


def alignment(log: dict[str, np.ndarray], ulog, max_lag: float = 0.02, rows=None) -> dict:
    """How well the logged estimate (x, y, z at t_vehicle) matches the ULog's
    vehicle_local_position, i.e. whether t_vehicle and the ULog share one clock.

    max_err_m: max |ULog sample at or before t_vehicle - logged| (m, worst axis);
    best_lag_s / max_err_best_m: the same with t_vehicle shifted by the lag in
    [-max_lag, max_lag] (1 ms steps) that minimizes it; matched_fraction: rows equal (0.1 mm,
    float32) to some ULog sample within +-max_lag of t_vehicle; match_dt_median_s: median
    time of that sample minus t_vehicle (a clock offset would show here); rows: used.
    rows (argument): boolean mask of log rows (default: all with finite data)."""
    ekf = topic(ulog, LPOS)
    tv = np.asarray(log["t_vehicle"], float)
    est = _xyz(log)
    m = np.isfinite(tv) & np.all(np.isfinite(est), axis=1)
    if rows is not None:
        m &= rows
    tv, est = tv[m], est[m]
    nan = float("nan")
    if not len(tv):
        return {"max_err_m": nan, "best_lag_s": nan, "max_err_best_m": nan,
                "matched_fraction": nan, "match_dt_median_s": nan, "rows": 0}
    src, ts = _xyz(ekf), ekf["t"]
    best, at0 = (math.inf, nan), nan
    for lag in np.round(np.arange(-max_lag, max_lag + 1e-9, 0.001), 6):
        u, _ = _zoh(ts, src, tv - lag + 0.0005)  # +0.5 ms: time_boot_ms is truncated to ms
        err = np.abs(u - est).max(axis=1)
        worst = float(np.nanmax(err)) if np.any(np.isfinite(err)) else math.inf
        if lag == 0.0:
            at0 = worst
        if worst < best[0] or (worst == best[0] and abs(lag) < abs(best[1])):
            best = (worst, float(lag))
    # exact matches: every ULog sample within +-max_lag of each row (a handful at 125 Hz)
    lo = np.searchsorted(ts, tv - max_lag, side="left")
    hi = np.searchsorted(ts, tv + max_lag, side="right")
    dts = []
    for k in range(len(tv)):
        if hi[k] > lo[k]:
            e = np.abs(src[lo[k]:hi[k]] - est[k]).max(axis=1)
            j = int(np.argmin(e))
            if e[j] <= 1e-4:
                dts.append(ts[lo[k] + j] - tv[k])
    return {"max_err_m": at0, "best_lag_s": best[1], "max_err_best_m": best[0],
            "matched_fraction": len(dts) / len(tv),
            "match_dt_median_s": float(np.median(dts)) if dts else nan, "rows": int(len(tv))}


def estimate_error(ulog_path: str | Path, t0: float | None = None, t1: float | None = None
                   ) -> dict:
    """EKF estimate (vehicle_local_position) minus ground truth, from the ULog alone, over
    PX4 boot time [t0, t1] s (None: whole log once the EKF has an origin). Both frames:
    mean_raw (m per axis, SIH frame), mean / rms / max (EKF frame), the origin offset
    (EKF origin in SIH frame, m), samples."""
    u = load(ulog_path, [LPOS, LPOS_GT])
    ekf = topic(u, LPOS)
    t = ekf["t_sample"]
    origin = ekf_origin_in_gt_frame(u, t)
    gt = topic(u, LPOS_GT)
    gt_raw = _interp(gt["t_sample"], _xyz(gt), t)
    m = np.all(np.isfinite(origin), axis=1) & np.all(np.isfinite(gt_raw), axis=1)
    if t0 is not None:
        m &= t >= t0
    if t1 is not None:
        m &= t <= t1
    est = _xyz(ekf)[m]
    e_raw = est - gt_raw[m]
    e = e_raw + origin[m]
    return {
        "mean_raw": e_raw.mean(axis=0).tolist() if m.any() else [math.nan] * 3,
        "mean": e.mean(axis=0).tolist() if m.any() else [math.nan] * 3,
        "rms": np.sqrt((e * e).mean(axis=0)).tolist() if m.any() else [math.nan] * 3,
        "max": np.abs(e).max(axis=0).tolist() if m.any() else [math.nan] * 3,
        "origin_offset": origin[m].mean(axis=0).tolist() if m.any() else [math.nan] * 3,
        "samples": int(m.sum()),
    }


def ground_truth_rmse(flight_csv_path: str | Path | dict, ulog_path: str | Path,
                      start_window: float = 1.0) -> dict:
    """The paper's RMSe (per axis and total) of ground truth against the reference over the
    flight log's tracking rows, in the variants described in the module docstring:
    {"gt", "gt_geodetic", "gt_raw", "estimate"} each {"x", "y", "z", "psi", "total"} (m, rad).
    Also: "est_minus_gt" {"mean", "rms", "max"} per axis (m, EKF frame, tracking rows),
    "origin_offset" (EKF origin in SIH frame, m, at tracking start), "start_offset" (estimate
    - truth at tracking start, EKF frame, m: added to ground truth for "gt"), "alignment"
    (see alignment(); over the tracking rows), "rows" (used), "window" (t and t_vehicle
    span, s). flight_csv_path may also be a read_log() dict."""
    log = flight_csv_path if isinstance(flight_csv_path, dict) else read_log(flight_csv_path)
    if "t_vehicle" not in log:
        raise ValueError("flight log has no t_vehicle column (PX4 boot time): not an app log")
    u = load(ulog_path, [LPOS, LPOS_GT, ATT_GT])
    tracking = (log["phase"] == "tracking") if "phase" in log else np.ones(len(log["t"]), bool)
    tv_all = np.asarray(log["t_vehicle"], float)
    rows = tracking & np.isfinite(tv_all)
    tv = tv_all[rows]
    sel = {k: np.asarray(log[k], float)[rows]
           for k in ("t", "x", "y", "z", "xr", "yr", "zr", "psi", "psir")}
    origin = ekf_origin_in_gt_frame(u, tv)
    gt = gt_in_ekf_frame(u, tv)
    psi = gt_yaw(u, tv)
    ok = np.all(np.isfinite(gt), axis=1) & np.isfinite(psi)
    sel = {k: v[ok] for k, v in sel.items()}
    tv, gt, psi, origin = tv[ok], gt[ok], psi[ok], origin[ok]
    est = np.column_stack([sel["x"], sel["y"], sel["z"]])

    def variant(pos: np.ndarray) -> dict[str, float]:
        return rmse({**sel, "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "psi": psi})

    d = est - gt
    start = tv <= (tv[0] + start_window) if len(tv) else np.zeros(0, bool)
    start_offset = d[start].mean(axis=0) if start.any() else np.full(3, np.nan)
    nan3 = [math.nan] * 3
    out = {
        "gt": variant(gt + start_offset),
        "gt_geodetic": variant(gt),
        "gt_raw": variant(gt + origin),
        "estimate": rmse(sel),
        "est_minus_gt": {
            "mean": d.mean(axis=0).tolist() if len(d) else nan3,
            "rms": np.sqrt((d * d).mean(axis=0)).tolist() if len(d) else nan3,
            "max": np.abs(d).max(axis=0).tolist() if len(d) else nan3,
        },
        "origin_offset": origin[0].tolist() if len(origin) else nan3,
        "start_offset": start_offset.tolist(),
        "alignment": alignment(log, u, rows=tracking),
        "rows": int(len(tv)),
        "window": {"t": [float(sel["t"][0]), float(sel["t"][-1])] if len(tv) else [],
                   "t_vehicle": [float(tv[0]), float(tv[-1])] if len(tv) else []},
    }
    return out


def format_report(r: dict) -> str:
    """A few lines for the terminal from a ground_truth_rmse() result."""
    lines = [f"RMSe over {r['rows']} tracking rows (m, rad)      "
             + "  ".join(f"{k:>7}" for k in (*AXES, "total"))]
    for name, label in (("estimate", "estimate vs reference"),
                        ("gt", "ground truth, anchored at start"),
                        ("gt_geodetic", "ground truth, EKF frame (geodetic)"),
                        ("gt_raw", "ground truth, SIH frame (raw)")):
        lines.append(f"  {label:<34}" + "  ".join(f"{r[name][k]:7.4f}" for k in (*AXES, "total")))
    e = r["est_minus_gt"]
    lines.append("  estimate - ground truth mean/rms m: "
                 + ", ".join(f"{m:+.3f}/{s:.3f}" for m, s in zip(e["mean"], e["rms"], strict=True)))
    a = r["alignment"]
    lines.append(f"  clock check: logged vs ULog estimate max {a['max_err_best_m'] * 1e3:.2f} mm "
                 f"at lag {a['best_lag_s'] * 1e3:.0f} ms ({a['rows']} rows)")
    h = r.get("hover_thrust")
    if h and h.get("px4_estimate") is not None:
        lines.append(f"  thrust check: PX4 hover-thrust estimate {h['px4_estimate']:.4f}, "
                     f"airframe m g / (4 f_max) {h['airframe']:.4f} ({h['difference_pct']:+.1f} %)")
    return "\n".join(lines)


def hover_thrust(path: str | Path, t0: float | None = None, t1: float | None = None
                 ) -> float | None:
    """PX4's own hover-thrust estimate (hover_thrust_estimate.hover_thrust, normalised thrust
    in [0, 1]): the median of its valid samples (between boot times t0 and t1 s if given), or
    None if it is not logged or never valid. Checks our thrust normalisation against the
    vehicle: an airframe whose m g / (4 f_max) differs from it scales every thrust command."""
    try:
        h = topic(load(path, ["hover_thrust_estimate"]), "hover_thrust_estimate")
    except KeyError:
        return None
    ok = h["valid"].astype(bool) & np.isfinite(h["hover_thrust"])
    if t0 is not None:
        ok &= h["t"] >= t0
    if t1 is not None:
        ok &= h["t"] <= t1
    return float(np.median(h["hover_thrust"][ok])) if np.any(ok) else None
