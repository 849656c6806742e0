"""The one way to get a vehicle to fly: the bundled PX4-like simulator, a real PX4 SITL, or one
already running at a URL (hardware, or a SITL started by hand), optionally behind the link
fault proxy.

    with open_vehicle(VehicleKind.PX4, run_dir) as v:       # or BUNDLED, or URL (url=...)
        fly(FlyOptions(url=v.url, airframe=v.airframe, gains=v.gains_for(name), ...))
    v.ground_truth(log)                                      # PX4: RMSe against the ULog

What each kind can do is in its Capabilities (outputs it follows, default airframe and gains,
ground truth after the flight). BUNDLED: sim/ in its own process (real timing), or in this
process when `bundled` options are given (tests that look inside the vehicle). PX4: PX4's own
flight stack with its SIH quadrotor (offboard.px4_sitl: $PX4_SITL, else ../shared/px4-sitl/run);
its ULog is copied into run_dir when PX4 stops. `faults`: a LinkFaults puts tools/linkfault.py's
proxy between the vehicle and the app (v.proxy; v.url is then the proxy's app side).
"""

from __future__ import annotations

import contextlib
import enum
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from offboard.config import ConfigError


class VehicleKind(str, enum.Enum):
    BUNDLED = "bundled"
    PX4 = "px4"
    URL = "url"  # already running: the app only connects


#: the kinds `--vehicle` offers (a URL is `offboard fly --connect`)
VEHICLES = (VehicleKind.BUNDLED.value, VehicleKind.PX4.value)
#: what flies on PX4 SITL when the user does not say: its own airframe, our gains for it
PX4_AIRFRAME = "px4_sih"
PX4_GAINS = "px4_sih"
BUNDLED_AIRFRAME = "paper_hw"


def add_px4_param_argument(p) -> None:
    """--px4-param NAME=VALUE (repeatable) on an argparse parser: PX4 parameters at boot."""
    p.add_argument("--px4-param", dest="px4_param", action="append", default=None,
                   metavar="NAME=VALUE",
                   help="PX4 SITL parameter at boot, merged over config/sim/px4_sitl.yaml's "
                        "(repeatable; --vehicle px4 only), e.g. SIH_MASS=2.4 for another SIH "
                        "airframe")
    add_px4_instance_argument(p, "any of 0-15")


def add_px4_instance_argument(p, default: str) -> None:
    """--px4-instance N (repeatable): the PX4 SITL instances a command may start PX4 on."""
    p.add_argument("--px4-instance", dest="px4_instance", action="append", type=int,
                   default=None, metavar="N",
                   help="PX4 SITL instance number(s) to pick a free one from (repeatable; "
                        f"default {default})")


def px4_params_from_args(args) -> dict[str, float] | None:
    """The PX4 parameters of --px4-param merged over config/sim/px4_sitl.yaml's (None: none
    given, open_vehicle's default); ConfigError (one line) on a bad one or another vehicle."""
    items = getattr(args, "px4_param", None)
    if not items:
        return None
    if getattr(args, "vehicle", None) != VehicleKind.PX4.value:
        raise ConfigError("--px4-param: only with --vehicle px4 (PX4 SITL's parameters)")
    from offboard.px4_sitl import parse_param_overrides, sitl_params

    return sitl_params(parse_param_overrides(items))


@dataclass(frozen=True)
class Capabilities:
    """outputs: the control outputs the vehicle follows (offboard.app.output); airframe: its
    airframe file when the user names none; gains: the EHGO gains for it (None: the
    controller's own default); ground_truth: a ULog with PX4's ground truth after the flight."""

    outputs: tuple[str, ...]
    airframe: str | None
    gains: str | None
    ground_truth: bool


CAPABILITIES = {
    # the bundled vehicle says it is PX4 1.13: it follows actuator setpoints too
    VehicleKind.BUNDLED: Capabilities(("actuator", "rates", "position"), BUNDLED_AIRFRAME,
                                      None, False),
    # PX4 >= 1.14 ignores SET_ACTUATOR_CONTROL_TARGET in offboard (docs/px4.md)
    VehicleKind.PX4: Capabilities(("rates", "position"), PX4_AIRFRAME, PX4_GAINS, True),
    # unknown until the preflight reads its version: the user says which airframe it is
    VehicleKind.URL: Capabilities(("actuator", "rates", "position"), None, None, False),
}


@dataclass(frozen=True)
class LinkFaults:
    """The fault proxy between vehicle and app (tools/linkfault.py): up / down are
    DirectionFaults keyword dicts (app -> vehicle, vehicle -> app), seed one seed for both,
    down_transform an optional downlink rewriter (tools/wire_hostile.py)."""

    up: dict = field(default_factory=dict)
    down: dict = field(default_factory=dict)
    seed: int = 1
    down_transform: Callable | None = None


@dataclass
class RunningVehicle:
    """A running vehicle: url to connect MAVSDK to, its airframe, where its logs go."""

    kind: VehicleKind
    url: str
    airframe: str
    run_dir: Path | None
    system_id: int = 1
    px4: object | None = None  # offboard.px4_sitl.Px4Sitl while it runs
    sim: object | None = None  # sim.vehicle.Endpoints of the bundled vehicle
    proxy: object | None = None  # tools.linkfault(_process) proxy with LinkFaults
    ulogs: list[Path] = field(default_factory=list)  # filled when PX4 has stopped

    @property
    def capabilities(self) -> Capabilities:
        return CAPABILITIES[self.kind]

    def gains_for(self, controller: str, gains: str | None = None) -> str | None:
        """--gains as given, else the vehicle's own set for the EHGO controllers, else None
        (offboard.app.flight.flight_gains picks the default)."""
        from offboard.control.factory import EHGO_CONTROLLERS

        if gains is None and controller in EHGO_CONTROLLERS:
            return self.capabilities.gains
        return gains

    def output_for(self, controller: str, output: str) -> str:
        """px4-native always flies position setpoints; otherwise `output` when the vehicle
        follows it, else rates (PX4 v1.14+ follows no actuator setpoints)."""
        if controller == "px4-native":
            return "position"
        return output if output in self.capabilities.outputs else "rates"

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


#: the bundled vehicle's own output in a run directory (its first line and exit summary)
VEHICLE_LOG = "vehicle.txt"


@contextlib.contextmanager
def bundled_vehicle(sim_config: str, seed: int, airframe: str = BUNDLED_AIRFRAME,
                    speed: float | None = None, lockstep: bool = False,
                    port_offboard: int | None = None,
                    run_dir: Path | None = None) -> Iterator:
    """The bundled vehicle in a subprocess (its own GIL: real timing), in real time, at
    `speed` x real time, or in lockstep; sending to port_offboard (None: a free port). Yields
    its sim.vehicle.Endpoints; UserError (one line) when it cannot start. run_dir: where its
    own account of the run goes (VEHICLE_LOG: environment, seed, timing summary)."""
    from offboard.cli import UserError
    from sim.vehicle import spawn_vehicle

    args = ["--config", sim_config, "--seed", str(seed), "--airframe", airframe]
    if lockstep:
        args += ["--lockstep", "--lockstep-timeout", "0.003"]
    elif speed is not None:
        args += ["--speed", str(speed)]
    if port_offboard is not None:
        args += ["--port-offboard", str(port_offboard)]
    with contextlib.ExitStack() as stack:
        try:
            ep = stack.enter_context(spawn_vehicle(
                args, stderr_path=None if run_dir is None else run_dir / VEHICLE_LOG))
        except RuntimeError as e:
            raise UserError(f"cannot start the bundled vehicle: {e}") from None
        yield ep


@contextlib.contextmanager
def open_vehicle(kind: str | VehicleKind, run_dir: str | Path | None, sim: str = "windy",
                 seed: int = 7, lockstep: bool = False, speed: float | None = None,
                 airframe: str | None = None, *, url: str | None = None,
                 faults: LinkFaults | None = None, bundled=None,
                 px4_instances: Iterable[int] | None = None,
                 px4_params: dict[str, float] | None = None,
                 ready_timeout: float = 60.0) -> Iterator[RunningVehicle]:
    """Start the vehicle, yield it, stop it (always). ConfigError (one line) for an unknown
    kind or a PX4 SITL that cannot be found or started.

    sim / seed / lockstep / speed: the bundled vehicle's environment, seed and clock;
    bundled: sim.vehicle.VehicleOptions to run it in this process instead (v.sim.vehicle is
    then the Vehicle itself). url: the URL kind's address. faults: put the fault proxy between
    vehicle and app. px4_instances: PX4 instance numbers to pick a free one from (default
    offboard.px4_sitl's); px4_params: PX4 parameters at boot (None: config/sim/px4_sitl.yaml)."""
    try:
        kind = VehicleKind(kind)
    except ValueError:
        raise ConfigError(f"--vehicle: expected one of {', '.join(VEHICLES)}, "
                          f"got {kind!r}") from None
    if run_dir is not None:  # None: nothing to keep (a test's vehicle)
        run_dir = Path(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
    af = airframe or CAPABILITIES[kind].airframe
    with contextlib.ExitStack() as stack:
        if kind is VehicleKind.URL:
            if not url:
                raise ConfigError("a vehicle at a URL needs the URL (--connect)")
            if faults is not None:
                raise ConfigError("the fault proxy needs a vehicle it starts (bundled or px4)")
            if af is None:
                raise ConfigError("a vehicle at a URL needs its airframe (--airframe)")
            yield RunningVehicle(kind, url, af, run_dir)
            return
        if kind is VehicleKind.BUNDLED:
            v = RunningVehicle(kind, "", af, run_dir)
            port = _proxy(stack, v, faults, 0) if faults is not None else None
            if bundled is not None:
                import dataclasses

                from sim.vehicle import start_vehicle

                opts = bundled if port is None else dataclasses.replace(bundled,
                                                                        port_offboard=port)
                ep = stack.enter_context(start_vehicle(opts))
            else:
                ep = stack.enter_context(bundled_vehicle(sim, seed, af, speed, lockstep,
                                                         port_offboard=port, run_dir=run_dir))
            v.sim, v.system_id = ep, ep.system_id
            v.url = v.url or ep.offboard_url
            yield v
            return
        from offboard.px4_sitl import Px4SitlError, find_px4_sitl, instance_ports, px4_sitl

        launcher = find_px4_sitl()
        if launcher is None:
            raise ConfigError("--vehicle px4: no PX4 SITL found; set PX4_SITL to a "
                              "PX4-Autopilot checkout built with `make px4_sitl sihsim_quadx` "
                              "(or a launcher)")
        v = RunningVehicle(kind, "", af, run_dir)
        extra = {} if px4_instances is None else {"instances": px4_instances}
        try:
            # PX4 stops (and its ULog is copied into run_dir) when the block ends; ground_truth()
            # is for after the `with`
            with px4_sitl(launcher=launcher, ulog_dest=run_dir, keep_workdir=False,
                          params=px4_params, ready_timeout=ready_timeout, **extra) as px4:
                v.px4, v.system_id, v.url = px4, px4.system_id, px4.offboard_url
                if faults is not None:
                    # PX4 sends to 14540+N: the proxy takes that port once PX4 checked it free
                    _proxy(stack, v, faults, instance_ports(px4.instance)[0])
                yield v
                stack.close()  # the proxy goes before PX4 does
        except Px4SitlError as e:
            raise ConfigError(f"--vehicle px4: {e}") from None
        finally:
            if v.px4 is not None:
                v.ulogs = list(getattr(v.px4, "saved_ulogs", []) or [])


def _proxy(stack: contextlib.ExitStack, v: RunningVehicle, faults: LinkFaults,
           vehicle_port: int) -> int:
    """Start the fault proxy on vehicle_port (0: any free port) in front of a free app port;
    v.proxy and v.url set. Returns the port the vehicle must send to. Without a down_transform
    the proxy runs in its own process (tools/linkfault_process.py: an app flying in this
    process does not delay its sends); a transform is the caller's code and runs here."""
    from sim.vehicle import free_udp_port
    from tools.linkfault import DirectionFaults, LinkFaultProxy
    from tools.linkfault_process import LinkFaultProcess

    app_port = free_udp_port()
    up, down = DirectionFaults(**faults.up), DirectionFaults(**faults.down)
    if faults.down_transform is None:
        proxy = LinkFaultProcess(vehicle_port, app_port, up=up, down=down, seed=faults.seed)
    else:
        proxy = LinkFaultProxy(vehicle_port, app_port, up=up, down=down, seed=faults.seed,
                               down_transform=faults.down_transform)
    v.proxy = stack.enter_context(proxy)
    v.url = f"udpin://0.0.0.0:{app_port}"
    return v.proxy.vehicle_port
