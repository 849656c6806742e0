"""Real PX4 SITL (PX4's flight stack with its built-in SIH quadrotor physics) as a vehicle.

Used by the app, the `offboard px4-sitl` command and the tests:

    with px4_sitl(ulog_dest="runs/px4") as px4:      # picks a free instance, waits for "Ready"
        fly(FlyOptions(url=px4.offboard_url, ...))    # udpin://0.0.0.0:14540+N
    px4.newest_ulog()                                 # runs/px4/<...>.ulg, ground truth inside

Where PX4 comes from (`find_px4_sitl`): the env var PX4_SITL if set, else the repository's
../shared/px4-sitl/run. PX4_SITL may name
  (a) a launcher script taking `-i N -w DIR -s SPEED` (like ../shared/px4-sitl/run), or a
      directory holding an executable `run`;
  (b) a PX4-Autopilot checkout after `make px4_sitl sihsim_quadx` (build/px4_sitl_default/bin/px4
      and build/px4_sitl_default/etc), or that build directory itself (bin/px4 + etc);
  (c) a px4 binary (its start-up files are looked for in ../etc).
For (b) and (c) we start `px4 -d -i N -w WORKDIR ETC` with PX4_SIMULATOR=sihsim,
PX4_SIM_MODEL=sihsim_quadx and PX4_SIM_SPEED_FACTOR: the same environment PX4's own
`make px4_sitl sihsim_quadx` target sets (simulator_sih/CMakeLists.txt); rcS maps the model
name to airframe 10040 and px4-rc.simulator starts SIH when PX4_SIMULATOR=sihsim.

PX4 instance N binds UDP 14580+N (offboard link) and 18570+N (GCS link), sends to 14540+N,
takes the lock /tmp/px4_lock-N and has system id N+1. An instance is "free" when all three
ports can be bound and no running PX4 holds that lock.

Stopping: SIGINT to PX4's process group (PX4 shuts its modules down and the logger closes the
ULog; measured 0.2-1.3 s), then SIGTERM, then SIGKILL, and the group is swept with SIGKILL before
the leader is reaped (while it is a zombie its group id cannot be reused), so no px4 process is
left behind even if the body raised. A SIGKILL of *this* Python process cannot be caught: PX4
then keeps running; its pid is in WORKDIR/px4.pid.
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from offboard.config import CONFIG_DIR, REPO_ROOT, ConfigError, Section

ENV_VAR = "PX4_SITL"
DEFAULT_LAUNCHER = REPO_ROOT.parent / "shared" / "px4-sitl" / "run"
READY_TEXT = "Ready for takeoff!"
#: instance numbers tried when none is given (PX4's port scheme allows far more; 16 is plenty)
DEFAULT_INSTANCES = range(0, 16)
OFFBOARD_PORT = 14540  # PX4 sends to 14540+N: the app listens there (udpin)
PX4_OFFBOARD_BIND = 14580  # PX4's offboard link binds 14580+N
PX4_GCS_BIND = 18570  # PX4's GCS link binds 18570+N
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


class Px4SitlError(RuntimeError):
    """PX4 SITL did not start or stop as expected; str() is one line for the user."""


#: PX4 parameters set on every SITL start (config/sim/px4_sitl.yaml: SIH's sensor noise for EKF2)
SITL_PARAMS_FILE = CONFIG_DIR / "sim" / "px4_sitl.yaml"


def load_sitl_params(path: str | Path = SITL_PARAMS_FILE) -> dict[str, float]:
    """{PX4 name: value} from a px4_sitl.yaml (one-line ConfigError on a bad file)."""
    s = Section.from_file(Path(path))
    sec = s.section("params")
    out = {}
    for name in list(sec.data):
        sec.check(name, re.fullmatch(r"[A-Z][A-Z0-9_]{0,15}", str(name)) is not None,
                  "expected a PX4 parameter name (A-Z, 0-9, _; at most 16 characters)")
        out[str(name)] = sec.number(name)
    sec.done()
    s.done()
    return out


def parse_param_overrides(items: Iterable[str] | None,
                          flag: str = "--px4-param") -> dict[str, float]:
    """{PX4 name: value} from NAME=VALUE strings (a CLI flag's values; later ones win);
    one-line ConfigError naming `flag` and what was expected on a bad one."""
    out: dict[str, float] = {}
    for item in items or ():
        name, eq, value = str(item).partition("=")
        name = name.strip()
        if not eq or re.fullmatch(r"[A-Z][A-Z0-9_]{0,15}", name) is None:
            raise ConfigError(f"{flag}: expected NAME=VALUE with a PX4 parameter name (A-Z, "
                              f"0-9, _; at most 16 characters), got {item!r}")
        try:
            v = float(value)
        except ValueError:
            v = float("nan")
        if not math.isfinite(v):
            raise ConfigError(f"{flag}: expected a finite number after {name}=, got {value!r}")
        out[name] = v
    return out


def sitl_params(overrides: dict[str, float] | None = None) -> dict[str, float]:
    """config/sim/px4_sitl.yaml's parameters (SIH's sensor noise for EKF2) with `overrides`
    (e.g. a changed SIH airframe: SIH_MASS, SIH_T_MAX, ...) merged over them."""
    return {**load_sitl_params(), **(overrides or {})}


def param_environment(params: dict[str, float]) -> dict[str, str]:
    """PX4_PARAM_<NAME>=value: PX4's rcS sets each after the airframe, before EKF2 starts."""
    return {f"PX4_PARAM_{k}": f"{float(v):g}" for k, v in params.items()}


# --------------------------------------------------------------------------------- discovery
@dataclass(frozen=True)
class Px4Launcher:
    """How to start PX4 SITL. kind: "script" (takes -i/-w/-s), "binary" (px4 itself, with
    etc its start-up files); path: the script or binary; source: where we found it."""

    kind: Literal["script", "binary"]
    path: Path
    etc: Path | None = None
    source: str = "default"

    def command(self, instance: int, workdir: Path, speed: float) -> tuple[list[str], dict]:
        """argv and extra environment to start instance N in workdir at speed (sim time/real)."""
        if self.kind == "script":
            return ([str(self.path), "-i", str(instance), "-w", str(workdir), "-s", f"{speed:g}"],
                    {})
        assert self.etc is not None
        px4 = _binary_with_module_links(self.path, workdir)
        env = {"PX4_SIMULATOR": "sihsim", "PX4_SIM_MODEL": "sihsim_quadx",
               "PX4_SIM_SPEED_FACTOR": f"{speed:g}"}
        return [str(px4), "-d", "-i", str(instance), "-w", str(workdir), str(self.etc)], env

    def describe(self) -> str:
        via = f" ({ENV_VAR})" if self.source == ENV_VAR else ""
        return f"{self.path}{via}"


def _binary_with_module_links(px4: Path, workdir: Path) -> Path:
    """The px4 binary to exec. The start script runs each module as `px4-<name>` found next to
    the binary (PX4 puts the binary's directory on PATH). A build directory has those links;
    a bare binary (e.g. a copied one) gets them made in WORKDIR/bin, from px4-alias.sh."""
    bindir = px4.parent
    if (bindir / "px4-commander").exists() or not (bindir / "px4-alias.sh").is_file():
        return px4
    local = workdir / "bin"
    local.mkdir(parents=True, exist_ok=True)
    shutil.copy2(bindir / "px4-alias.sh", local / "px4-alias.sh")
    alias = re.compile(r"^alias [a-z0-9_]+='px4-([a-z0-9_]+) ", re.M)
    for name in ["", *alias.findall((bindir / "px4-alias.sh").read_text())]:
        link = local / (f"px4-{name}" if name else "px4")
        if not link.is_symlink():
            link.symlink_to(px4.resolve())
    return local / "px4"


def _executable(p: Path) -> bool:
    return p.is_file() and os.access(p, os.X_OK)


def launcher_from_path(path: str | Path, source: str = ENV_VAR) -> Px4Launcher:
    """Interpret a user-given path (a script, a PX4 checkout or build directory, a px4 binary).
    Raises ConfigError (one line: the variable, the path, what was expected)."""
    p = Path(path).expanduser()
    expected = ("expected a launcher script (like ../shared/px4-sitl/run), a PX4-Autopilot "
                "checkout built with `make px4_sitl sihsim_quadx` "
                "(build/px4_sitl_default/bin/px4), or a px4 binary")
    if p.is_dir():
        for build in (p / "build" / "px4_sitl_default", p):
            if _executable(build / "bin" / "px4") and (build / "etc").is_dir():
                return Px4Launcher("binary", build / "bin" / "px4", build / "etc", source)
        if _executable(p / "run"):
            return Px4Launcher("script", p / "run", None, source)
        raise ConfigError(f"{source}={path}: directory has no build/px4_sitl_default/bin/px4, "
                          f"bin/px4 + etc, or run; {expected}")
    if not p.exists():
        raise ConfigError(f"{source}={path}: no such file or directory; {expected}")
    if not _executable(p):
        raise ConfigError(f"{source}={path}: not executable; {expected}")
    if p.name == "px4":
        etc = p.resolve().parent.parent / "etc"
        if not (etc / "init.d-posix").is_dir():
            raise ConfigError(f"{source}={path}: px4 binary without its start-up files "
                              f"({etc}/init.d-posix not found); {expected}")
        return Px4Launcher("binary", p, etc, source)
    return Px4Launcher("script", p, None, source)


def find_px4_sitl(environ: dict[str, str] | None = None) -> Px4Launcher | None:
    """The PX4 SITL to use: $PX4_SITL if set (ConfigError if it is not usable), else the
    repository's ../shared/px4-sitl/run if it exists, else None."""
    env = os.environ if environ is None else environ
    value = env.get(ENV_VAR, "").strip()
    if value:
        return launcher_from_path(value, ENV_VAR)
    if _executable(DEFAULT_LAUNCHER):
        return Px4Launcher("script", DEFAULT_LAUNCHER, None, "default")
    return None


# ---------------------------------------------------------------------------- free instance
def instance_ports(instance: int) -> tuple[int, int, int]:
    """UDP ports instance N needs: (app's 14540+N, PX4's 14580+N, PX4's GCS 18570+N)."""
    return OFFBOARD_PORT + instance, PX4_OFFBOARD_BIND + instance, PX4_GCS_BIND + instance


def _udp_free(port: int) -> bool:
    # no SO_REUSEADDR: binding 0.0.0.0 then fails if anything holds the port on any address
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
    return True


def _px4_lock_held(instance: int) -> bool:
    """True if a running PX4 holds /tmp/px4_lock-N (PX4 takes a POSIX write lock on it)."""
    path = f"/tmp/px4_lock-{instance}"
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return False
    try:
        fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # closing releases our probe lock
    return False


def instance_free(instance: int) -> bool:
    return not _px4_lock_held(instance) and all(_udp_free(p) for p in instance_ports(instance))


def free_instance(candidates: Iterable[int] = DEFAULT_INSTANCES) -> int:
    """The first instance number whose ports are all bindable and whose PX4 lock is free."""
    tried = list(candidates)
    for n in tried:
        if instance_free(n):
            return n
    raise Px4SitlError(f"no free PX4 instance among {tried[0]}..{tried[-1]} "
                       "(UDP 14540+N, 14580+N, 18570+N or /tmp/px4_lock-N in use)")


# ------------------------------------------------------------------------------ the vehicle
@dataclass
class Px4Sitl:
    """A running (or stopped) PX4 SITL instance.

    ready_after: s from start to "Ready for takeoff!". returncode: PX4's exit status once
    stopped. ulog_ok: the newest ULog parsed without corruption after shutdown (None: not
    checked / no ULog). saved_ulogs: where the ULogs ended up after exit (ulog_dest)."""

    instance: int
    workdir: Path
    process: subprocess.Popen
    launcher: Px4Launcher
    speed: float = 1.0
    ready_after: float = float("nan")
    returncode: int | None = None
    ulog_ok: bool | None = None
    saved_ulogs: list[Path] = field(default_factory=list)

    @property
    def system_id(self) -> int:
        return self.instance + 1

    @property
    def offboard_port(self) -> int:
        return OFFBOARD_PORT + self.instance

    @property
    def offboard_url(self) -> str:
        """MAVSDK URL of PX4's offboard link (PX4 sends there; the app listens)."""
        return f"udpin://0.0.0.0:{self.offboard_port}"

    @property
    def output_path(self) -> Path:
        return self.workdir / "px4.out"

    def output(self) -> str:
        """PX4's console output so far (ANSI colours removed)."""
        try:
            return _ANSI.sub("", self.output_path.read_text(errors="replace"))
        except FileNotFoundError:
            return ""

    def running(self) -> bool:
        return self.returncode is None and self.process.poll() is None

    def ulogs(self) -> list[Path]:
        """The .ulg files, oldest first: the saved copies after exit, else WORKDIR/log/*/."""
        if self.saved_ulogs:
            return list(self.saved_ulogs)
        return sorted(self.workdir.glob("log/*/*.ulg"), key=lambda p: (p.stat().st_mtime, p))

    def newest_ulog(self) -> Path | None:
        logs = self.ulogs()
        return logs[-1] if logs else None

    def stop(self, sigint_timeout: float = 15.0, sigterm_timeout: float = 5.0) -> int:
        """Stop PX4 (idempotent): SIGINT, SIGTERM, SIGKILL to its group; always reaped.
        Returns the exit status."""
        if self.returncode is None:
            self.returncode = _stop_group(self.process, sigint_timeout, sigterm_timeout)
        return self.returncode


def output_tail(text: str, n: int = 3) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return " | ".join(lines[-n:]) if lines else "(no output)"


def _exited(pid: int) -> bool:
    """True once pid has exited, without reaping it (it stays a zombie, so its process group
    id cannot be taken by a new process while we still signal the group)."""
    try:
        info = os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
    except ChildProcessError:
        return True
    return info is not None


def _signal_group(pgid: int, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pgid, sig)


def _stop_group(proc: subprocess.Popen, sigint_timeout: float, sigterm_timeout: float) -> int:
    pgid = proc.pid  # start_new_session: PX4's launcher leads its own group
    for sig, timeout in ((signal.SIGINT, sigint_timeout), (signal.SIGTERM, sigterm_timeout),
                         (signal.SIGKILL, 5.0)):
        if _exited(proc.pid):
            break
        _signal_group(pgid, sig)
        t_end = time.monotonic() + timeout
        while not _exited(proc.pid) and time.monotonic() < t_end:
            time.sleep(0.05)
    # the leader has exited (zombie) or was killed: sweep helpers it may have left in its group,
    # and wait until they are gone (SIGKILL is delivered when the victim next runs: on a busy
    # host a swept helper was still listed as running right after killpg returned)
    _signal_group(pgid, signal.SIGKILL)
    t_end = time.monotonic() + 2.0
    while group_members(pgid) and time.monotonic() < t_end:
        time.sleep(0.02)
    return proc.wait()


def group_members(pgid: int) -> list[int]:
    """Live (non-zombie) processes whose process group is pgid (read from /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(d.name))
    return out


def _wait_ready(px4: Px4Sitl, timeout: float, t_start: float) -> None:
    t_end = t_start + timeout
    while True:
        out = px4.output()
        if READY_TEXT in out:
            px4.ready_after = time.monotonic() - t_start
            return
        code = px4.process.poll()
        if code is not None:
            raise Px4SitlError(f"PX4 SITL instance {px4.instance} exited with status {code} "
                               f"before {READY_TEXT!r} (see {px4.output_path}): {output_tail(out)}")
        if time.monotonic() > t_end:
            raise Px4SitlError(f"PX4 SITL instance {px4.instance} not {READY_TEXT!r} within "
                               f"{timeout:g} s (see {px4.output_path}): {output_tail(out)}")
        time.sleep(0.1)


@contextlib.contextmanager
def px4_sitl(instance: int | None = None, workdir: str | Path | None = None, speed: float = 1.0,
             ready_timeout: float = 60.0, launcher: Px4Launcher | None = None,
             ulog_dest: str | Path | None = None, keep_workdir: bool = True,
             instances: Iterable[int] = DEFAULT_INSTANCES,
             check_ulog: bool = True, sigint_timeout: float = 15.0,
             params: dict[str, float] | None = None) -> Iterator[Px4Sitl]:
    """Start PX4 SITL, wait until it can arm, yield a Px4Sitl, stop it on exit.

    instance: PX4 instance N (None: the first free one of `instances`). workdir: PX4's working
    directory (None: a fresh temporary one, so a fresh vehicle with default parameters).
    speed: PX4_SIM_SPEED_FACTOR (1 = real time). ready_timeout: s to wait for "Ready for
    takeoff!" (5-10 s idle, 10-30 s on a loaded 2-core machine). launcher: default
    find_px4_sitl(). ulog_dest: directory the ULogs (and px4.out) are copied to after PX4 has
    stopped. keep_workdir: False deletes a temporary workdir after that copy (a workdir the
    caller gave is never deleted). check_ulog: verify the newest ULog is complete after
    shutdown (result in .ulog_ok). sigint_timeout: s PX4 gets to shut down cleanly after
    SIGINT before SIGTERM. params: PX4 parameters set at boot (None: config/sim/px4_sitl.yaml,
    SIH's sensor noise for EKF2; {}: PX4's defaults). Raises Px4SitlError (one line) if PX4
    fails to start, ConfigError if no PX4 SITL is configured.
    """
    if launcher is None:
        launcher = find_px4_sitl()
        if launcher is None:
            raise ConfigError(f"no PX4 SITL: set {ENV_VAR} to a launcher script, a PX4 checkout "
                              f"or a px4 binary ({DEFAULT_LAUNCHER} not found)")
    if instance is None:
        instance = free_instance(instances)
    elif not instance_free(instance):
        raise Px4SitlError(f"PX4 instance {instance} is in use (UDP {instance_ports(instance)} "
                           f"or /tmp/px4_lock-{instance})")
    temporary = workdir is None
    wd = Path(tempfile.mkdtemp(prefix=f"px4-sitl-{instance}-") if temporary else workdir)
    wd = wd.resolve()
    wd.mkdir(parents=True, exist_ok=True)
    argv, extra_env = launcher.command(instance, wd, speed)
    extra_env = {**extra_env, **param_environment(load_sitl_params() if params is None
                                                  else params)}
    with open(wd / "px4.out", "wb") as out:
        t_start = time.monotonic()
        # own session/process group: a Ctrl-C in our terminal reaches only us (we then stop PX4
        # in order), and we can signal PX4 and every helper it spawns at once
        proc = subprocess.Popen(argv, cwd=wd, env={**os.environ, **extra_env},
                                stdin=subprocess.DEVNULL, stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)
    (wd / "px4.pid").write_text(f"{proc.pid}\n")
    px4 = Px4Sitl(instance, wd, proc, launcher, speed)
    try:
        _wait_ready(px4, ready_timeout, t_start)
        yield px4
    finally:
        px4.stop(sigint_timeout)
        newest = px4.newest_ulog()
        if check_ulog and newest is not None:
            from offboard.ulog import ulog_complete

            px4.ulog_ok = ulog_complete(newest)
        if ulog_dest is not None:
            px4.saved_ulogs = _save_outputs(px4, Path(ulog_dest))
        if temporary and not keep_workdir:
            shutil.rmtree(wd, ignore_errors=True)


def _save_outputs(px4: Px4Sitl, dest: Path) -> list[Path]:
    """Copy the ULogs as DEST/px4-<N>-<date>-<time>.ulg and px4.out beside them."""
    dest.mkdir(parents=True, exist_ok=True)
    saved = []
    for src in px4.ulogs():
        target = dest / f"px4-{px4.instance}-{src.parent.name}-{src.name}"
        shutil.copy2(src, target)
        saved.append(target)
    if px4.output_path.exists():
        shutil.copy2(px4.output_path, dest / f"px4-{px4.instance}.out")
    return saved
