"""The vehicle a flying command flies: the bundled PX4-like simulator or a real PX4 SITL.

    with open_vehicle("px4", run_dir) as v:      # or "bundled"
        fly(FlyOptions(url=v.url, airframe=v.airframe, gains=v.gains_for(name), ...))
        v.ground_truth(log)                      # PX4: RMSe against the ULog's ground truth

"bundled": sim/ in its own process (bundled_vehicle), paper_hw airframe.
"px4": PX4's own flight stack with its SIH quadrotor (offboard.px4_sitl: $PX4_SITL, else
../shared/px4-sitl/run), airframe and gains px4_sih; the ULog is copied next to the flight log
when PX4 stops, and ground_truth() reads `vehicle_local_position_groundtruth` from it.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from offboard.config import ConfigError

VEHICLES = ("bundled", "px4")
#: what flies on PX4 SITL when the user does not say: its own airframe, our gains for it
PX4_AIRFRAME = "px4_sih"
PX4_GAINS = "px4_sih"


@dataclass
class RunningVehicle:
    """A running vehicle: url to connect MAVSDK to, its airframe, where its logs go."""

    kind: str
    url: str
    airframe: str
    run_dir: Path
    px4: object | None = None  # offboard.px4_sitl.Px4Sitl while it runs
    ulogs: list[Path] = field(default_factory=list)  # filled when PX4 has stopped

    def gains_for(self, controller: str, gains: str | None = None) -> str | None:
        """--gains as given, else PX4's own set for the EHGO controllers on PX4, else None
        (offboard.app.flight.flight_gains picks the default)."""
        from offboard.control.factory import EHGO_CONTROLLERS

        if gains is None and self.kind == "px4" and controller in EHGO_CONTROLLERS:
            return PX4_GAINS
        return gains

    def output_for(self, controller: str, output: str) -> str:
        """px4-native always flies position setpoints; on PX4 v1.14+ everything else rates."""
        if controller == "px4-native":
            return "position"
        return "rates" if self.kind == "px4" else output

    def ground_truth(self, flight_csv: str | Path) -> dict | None:
        """ground_truth_rmse of the flight against the newest saved ULog (None: no ULog),
        with "hover_thrust": PX4's hover-thrust estimate beside our airframe's m g / (4 f_max)
        (the check of the thrust normalisation)."""
        if not self.ulogs:
            return None
        from offboard.airframe import load_airframe
        from offboard.ulog import ground_truth_rmse, hover_thrust

        r = ground_truth_rmse(flight_csv, self.ulogs[-1])
        est = hover_thrust(self.ulogs[-1], *r["window"]["t_vehicle"])
        ours = load_airframe(self.airframe).hover_thrust
        r["hover_thrust"] = {"px4_estimate": est, "airframe": round(ours, 4),
                             "difference_pct": None if est is None else
                             round(100.0 * (est - ours) / ours, 1)}
        return r


@contextlib.contextmanager
def bundled_vehicle(sim_config: str, seed: int, airframe: str = "paper_hw",
                    speed: float | None = None, lockstep: bool = False) -> Iterator:
    """The bundled vehicle in a subprocess (its own GIL: real timing), in real time, at
    `speed` x real time, or in lockstep. Yields its sim.vehicle.Endpoints; UserError (one line)
    when it cannot start."""
    from offboard.cli import UserError
    from sim.vehicle import spawn_vehicle

    args = ["--config", sim_config, "--seed", str(seed), "--airframe", airframe]
    if lockstep:
        args += ["--lockstep", "--lockstep-timeout", "0.003"]
    elif speed is not None:
        args += ["--speed", str(speed)]
    with contextlib.ExitStack() as stack:
        try:
            ep = stack.enter_context(spawn_vehicle(args))
        except RuntimeError as e:
            raise UserError(f"cannot start the bundled vehicle: {e}") from None
        yield ep


@contextlib.contextmanager
def open_vehicle(kind: str, run_dir: str | Path, sim: str = "windy", seed: int = 7,
                 lockstep: bool = False, speed: float | None = None,
                 airframe: str | None = None) -> Iterator[RunningVehicle]:
    """Start the vehicle, yield it, stop it (always). ConfigError for an unknown kind or a
    PX4 SITL that cannot be found or started (one line)."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if kind == "bundled":
        af = airframe or "paper_hw"
        with bundled_vehicle(sim, seed, airframe=af, speed=speed, lockstep=lockstep) as ep:
            yield RunningVehicle("bundled", ep.offboard_url, af, run_dir)
        return
    if kind != "px4":
        raise ConfigError(f"--vehicle: expected one of {', '.join(VEHICLES)}, got {kind!r}")
    from offboard.px4_sitl import Px4SitlError, find_px4_sitl, px4_sitl

    launcher = find_px4_sitl()
    if launcher is None:
        raise ConfigError("--vehicle px4: no PX4 SITL found; set PX4_SITL to a PX4-Autopilot "
                          "checkout built with `make px4_sitl sihsim_quadx` (or a launcher)")
    v = RunningVehicle("px4", "", airframe or PX4_AIRFRAME, run_dir)
    try:
        # PX4 stops (and its ULog is copied into run_dir) when the block ends; ground_truth()
        # is for after the `with`
        with px4_sitl(launcher=launcher, ulog_dest=run_dir, keep_workdir=False) as px4:
            v.px4, v.url = px4, px4.offboard_url
            yield v
    except Px4SitlError as e:
        raise ConfigError(f"--vehicle px4: {e}") from None
    finally:
        if v.px4 is not None:
            v.ulogs = list(getattr(v.px4, "saved_ulogs", []) or [])
