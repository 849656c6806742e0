"""The app's own flight.csv -> the identification fits, for a vehicle flown with `--output
actuator` (the bundled vehicle, PX4 <= 1.13), where the log holds what the rotors were asked:
sp_roll, sp_pitch, sp_yaw (normalised torque: offboard.allocation.Normalizer, torque over the
authority at hover) and sp_thrust (collective over 4 F).

Signals: body rates from the logged Euler angles (phi, theta, psi, on the vehicle's attitude
time t_vehicle) through w = E(phi, theta) (phi', theta', psi')', their derivatives central
differences; the body-z specific force from the logged NED position, f = R^T (p'' - g e3); the
commands act from the vehicle time of the sample they were computed from, so the delay found
is the whole loop's (telemetry age, cycle, link, the vehicle's step). With `--output rates` the
log lacks the torque the autopilot produced: identify refuses (fly the PX4 ULog path instead).
Only the collective is logged, not each rotor: the thrust curvature then rests on the
collective's spread alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from offboard.identify.fit import AXES, G, NotExcited, fit_axes, fit_thrust, gaussian_smooth
from offboard.identify.ulog import Identification
from offboard.log import read_log, read_meta

H = 0.004  # s, the grid (the app's 250 Hz cycle)
SMOOTH = 0.016  # s, Gaussian sigma: Euler angles differentiated twice need more smoothing


def identify_csv(path: str | Path, trim: float = 1.0) -> Identification:
    """Every fit on one flight.csv flown with the actuator output, over its tracking phase
    less trim s at each end. Raises NotExcited (one line) when the log cannot support them."""
    log = read_log(path)
    meta = read_meta(path)
    if "sp_roll" not in log:
        raise NotExcited(f"flight log output is {meta.get('output', '?')}: identification from "
                         "flight.csv needs --output actuator (the torque the rotors were asked); "
                         "with rates use the autopilot's ULog")
    tr = log["phase"] == "tracking" if "phase" in log else np.ones(len(log["t"]), bool)
    t_v = log["t_vehicle"][tr]
    keep = np.concatenate([[True], np.diff(t_v) > 0])  # one row per attitude sample
    rows = {k: v[tr][keep] for k, v in log.items() if v.dtype.kind == "f"}
    tv = rows["t_vehicle"]
    t0, t1 = tv[0] + trim, tv[-1] - trim
    tg = np.arange(t0, t1, H)

    def at(k: str, hold: bool = False) -> np.ndarray:
        if hold:
            i = np.clip(np.searchsorted(tv, tg, side="right") - 1, 0, len(tv) - 1)
            return rows[k][i]
        return np.interp(tg, tv, rows[k])

    phi, theta, psi = at("phi"), at("theta"), np.interp(tg, tv, np.unwrap(rows["psi"]))
    dphi, dth, dpsi = (np.gradient(a, H) for a in (phi, theta, psi))
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    w = np.column_stack([dphi - st * dpsi, cp * dth + sp * ct * dpsi, -sp * dth + cp * ct * dpsi])
    torque = np.column_stack([at(f"sp_{ax}", hold=True) for ax in AXES])
    axes, refused = fit_axes(H, torque, w, smooth=SMOOTH)
    thrust = None
    try:
        if not axes:
            raise NotExcited("thrust: needs the motor lag and delay of a rate-axis fit")
        tau = float(np.median([f.tau.value for f in axes.values()]))
        d = float(np.median([f.delay.value for f in axes.values()]))
        # the position is held between its (slower) updates: smooth before differentiating
        pos = [gaussian_smooth(at(k), SMOOTH, H) for k in ("x", "y", "z")]
        acc = [np.gradient(np.gradient(p, H), H) for p in pos]
        vel = [np.gradient(p, H) for p in pos]
        acc[2] = acc[2] - G
        # body z axis in NED (third column of R(phi, theta, psi), ZYX)
        zb = [cp * st * np.cos(psi) + sp * np.sin(psi), cp * st * np.sin(psi) - sp * np.cos(psi),
              cp * ct]
        fz = sum(a * z for a, z in zip(acc, zb, strict=True))
        vz = sum(v * z for v, z in zip(vel, zb, strict=True))
        coll = at("sp_thrust", hold=True)
        thrust = fit_thrust(H, np.column_stack([coll] * 4), fz, vz, tau, d, smooth=SMOOTH * 2)
    except NotExcited as e:
        refused["thrust"] = str(e)
    if not axes and thrust is None:
        raise NotExcited("; ".join(dict.fromkeys(refused.values())))
    return Identification(str(path), (float(t0), float(t1)), axes, thrust, refused, None,
                          {"normalization": "bundled"})
