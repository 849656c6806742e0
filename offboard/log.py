"""Flight log: one CSV row per control cycle, streamed to disk, and its reader.

Format: optional '# key: value' metadata lines, then a header row, then one row per cycle.
The fixed columns (FIXED_COLUMNS) come first, in this order, then any extra named columns the
writer declared (the app adds timing, the simulator truth). Units are SI, angles in rad:
  t s; x, y, z measured position (NED m); xr, yr, zr reference position; vxr, vyr, vzr reference
  velocity m/s; phi, theta, psi measured Euler angles; psir yaw reference; thrust u1 N;
  tau_x, tau_y, tau_z torques N m; phi_v, theta_v attitude setpoint of (12);
  p_sp, q_sp, r_sp body-rate setpoint rad/s; segment mission segment name.
Missing values are empty cells (read back as NaN).

Writing is cheap (one formatted line per row, buffered) and the file is flushed at least every
`flush_interval` seconds (1 s) and on close, so a reader (or a crash) sees at most the last
second missing. read_log() ignores an incomplete last line, so it is safe to read a log that is
still being written.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from offboard.types import Command, Measurement, Reference

FIXED_COLUMNS: tuple[str, ...] = (
    "t", "x", "y", "z", "xr", "yr", "zr", "vxr", "vyr", "vzr",
    "phi", "theta", "psi", "psir", "thrust", "tau_x", "tau_y", "tau_z",
    "phi_v", "theta_v", "p_sp", "q_sp", "r_sp", "segment",
)
TEXT_COLUMNS = frozenset({"segment"})


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, str):
        return v
    f = float(v)
    if math.isnan(f):
        return ""
    return f"{f:.9g}"


class FlightLog:
    """Streaming CSV writer (context manager).

    path: file to create (parent directories are made). extra_columns: names of additional
    columns, declared up front so the header is complete. meta: written as '# key: value' lines
    before the header (controller, mission, seed, ...). flush_interval: s between flushes.
    """

    def __init__(self, path: str | Path, extra_columns: Iterable[str] = (),
                 meta: Mapping[str, object] | None = None, flush_interval: float = 1.0) -> None:
        self.path = Path(path)
        extra = [c for c in extra_columns if c not in FIXED_COLUMNS]
        if len(set(extra)) != len(extra):
            raise ValueError(f"duplicate extra column in {extra}")
        for c in extra:
            if not c or any(ch in c for ch in ",\n\"#"):
                raise ValueError(f"bad column name {c!r}")
        self.columns: tuple[str, ...] = FIXED_COLUMNS + tuple(extra)
        self._index = {c: i for i, c in enumerate(self.columns)}
        self.flush_interval = float(flush_interval)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "w", newline="", buffering=1 << 16)  # noqa: SIM115
        for k, v in (meta or {}).items():
            self._fh.write(f"# {k}: {str(v).replace(chr(10), ' ')}\n")
        self._writer = csv.writer(self._fh, lineterminator="\n")
        self._writer.writerow(self.columns)
        self._fh.flush()
        self._last_flush = time.monotonic()
        self.rows = 0
        self.closed = False

    def write(self, meas: Measurement | None, ref: Reference | None, cmd: Command | None,
              segment: str = "", t: float | None = None, **extra) -> None:
        """One control cycle: measurement, reference, command (any may be None), segment name
        and extra columns by name. t defaults to meas.t."""
        row = [""] * len(self.columns)
        if meas is not None:
            p, e = meas.position, meas.euler
            row[1:4] = (_fmt(p[0]), _fmt(p[1]), _fmt(p[2]))
            row[10:13] = (_fmt(e[0]), _fmt(e[1]), _fmt(e[2]))
            if t is None:
                t = meas.t
        row[0] = _fmt(t)
        if ref is not None:
            p, v = ref.position, ref.velocity
            row[4:10] = (_fmt(p[0]), _fmt(p[1]), _fmt(p[2]), _fmt(v[0]), _fmt(v[1]), _fmt(v[2]))
            row[13] = _fmt(ref.yaw)
        if cmd is not None:
            tq, a, r = cmd.torque, cmd.attitude, cmd.body_rates
            row[14:18] = (_fmt(cmd.thrust), _fmt(tq[0]), _fmt(tq[1]), _fmt(tq[2]))
            row[18:20] = (_fmt(a[0]), _fmt(a[1]))
            row[20:23] = (_fmt(r[0]), _fmt(r[1]), _fmt(r[2]))
        row[23] = segment
        for k, v in extra.items():
            try:
                row[self._index[k]] = _fmt(v)
            except KeyError:
                raise KeyError(f"column {k!r} was not declared in extra_columns") from None
        self._emit(row)

    def write_row(self, values: Mapping[str, object]) -> None:
        """A row from a mapping column -> value (unknown names are an error, missing are empty)."""
        row = [""] * len(self.columns)
        for k, v in values.items():
            try:
                row[self._index[k]] = _fmt(v)
            except KeyError:
                raise KeyError(f"column {k!r} is not in this log") from None
        self._emit(row)

    def _emit(self, row: list[str]) -> None:
        if self.closed:
            raise ValueError(f"{self.path}: log is closed")
        self._writer.writerow(row)
        self.rows += 1
        now = time.monotonic()
        if now - self._last_flush >= self.flush_interval:
            self._fh.flush()
            self._last_flush = now

    def flush(self) -> None:
        if not self.closed:
            self._fh.flush()
            self._last_flush = time.monotonic()

    def close(self) -> None:
        if not self.closed:
            self._fh.flush()
            self._fh.close()
            self.closed = True

    def __enter__(self) -> FlightLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_meta(path: str | Path) -> dict[str, str]:
    """The '# key: value' lines at the top of a log."""
    meta: dict[str, str] = {}
    with open(path, newline="") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            k, _, v = line[1:].partition(":")
            meta[k.strip()] = v.strip()
    return meta


def read_log(path: str | Path) -> dict[str, np.ndarray]:
    """All columns of a log as numpy arrays (float; text columns such as segment as str).
    Empty cells are NaN. An incomplete last line (log still being written) is ignored."""
    text = Path(path).read_text()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    lines = [ln for ln in text.splitlines() if not ln.startswith("#")]
    if not lines:
        raise ValueError(f"{path}: not a flight log (no header)")
    reader = csv.reader(io.StringIO("\n".join(lines)))
    header = next(reader)
    rows = [r for r in reader if len(r) == len(header)]
    cols = list(zip(*rows, strict=True)) if rows else [()] * len(header)
    out: dict[str, np.ndarray] = {}
    for name, values in zip(header, cols, strict=True):
        if name in TEXT_COLUMNS:
            out[name] = np.array(values, dtype=str)
            continue
        try:
            out[name] = np.array([float(v) if v != "" else np.nan for v in values], dtype=float)
        except ValueError:
            out[name] = np.array(values, dtype=str)
    return out
