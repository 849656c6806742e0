"""Flight log: one CSV row per control cycle, streamed to disk, and its reader.

Format: optional '# key: value' metadata lines, then a header row, then one row per cycle.
The fixed columns (FIXED_COLUMNS) come first, in this order, then any extra named columns the
writer declared (the app adds timing, the simulator truth). Units are SI, angles in rad:
  t s; x, y, z measured position (NED m); xr, yr, zr reference position; vxr, vyr, vzr reference
  velocity m/s; phi, theta, psi measured Euler angles; psir yaw reference; thrust u1 N;
  tau_x, tau_y, tau_z torques N m; phi_v, theta_v attitude setpoint of (12);
  p_sp, q_sp, r_sp body-rate setpoint rad/s; segment mission segment name.
Missing values are empty cells, NaN is written as nan (both read back as NaN).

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


_F3 = ",".join(["%.9g"] * 3)
_F6 = ",".join(["%.9g"] * 6)
_F9 = ",".join(["%.9g"] * 9)


def _csv_text(v: str) -> str:
    """A text cell, quoted as CSV needs it."""
    if any(ch in v for ch in ',"\n\r'):
        return '"' + v.replace('"', '""') + '"'
    return v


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
        self._fh.write(",".join(self.columns) + "\n")
        self._n_extra = len(extra)
        self._extra_index = {c: i for i, c in enumerate(extra)}
        self._fh.flush()
        self._last_flush = time.monotonic()
        self.rows = 0
        self.closed = False

    def write(self, meas: Measurement | None, ref: Reference | None, cmd: Command | None,
              segment: str = "", t: float | None = None, **extra) -> None:
        """One control cycle: measurement, reference, command (any may be None), segment name
        and extra columns by name. t defaults to meas.t."""
        if meas is not None:
            if t is None:
                t = meas.t
            m = _F3 % tuple(meas.position.tolist()), _F3 % tuple(meas.euler.tolist())
        else:
            m = (",,", ",,")
        if ref is not None:
            r = _F6 % (*ref.position.tolist(), *ref.velocity.tolist())
            yaw = _fmt(ref.yaw)
        else:
            r, yaw = ",,,,,", ""
        if cmd is not None:
            a = cmd.attitude.tolist()
            c = _F9 % (float(cmd.thrust), *cmd.torque.tolist(), a[0], a[1],
                       *cmd.body_rates.tolist())
        else:
            c = ",,,,,,,,"
        parts = [_fmt(t), m[0], r, m[1], yaw, c, _csv_text(segment)]
        if self._n_extra:
            ex = [""] * self._n_extra
            for k, v in extra.items():
                i = self._extra_index.get(k)
                if i is None:
                    raise KeyError(f"column {k!r} was not declared in extra_columns")
                ex[i] = _fmt(v)
            parts.extend(ex)
        elif extra:
            raise KeyError(f"column {next(iter(extra))!r} was not declared in extra_columns")
        self._emit_line(",".join(parts))

    def write_row(self, values: Mapping[str, object]) -> None:
        """A row from a mapping column -> value (unknown names are an error, missing are empty)."""
        row = [""] * len(self.columns)
        for k, v in values.items():
            try:
                row[self._index[k]] = _csv_text(v) if isinstance(v, str) else _fmt(v)
            except KeyError:
                raise KeyError(f"column {k!r} is not in this log") from None
        self._emit_line(",".join(row))

    def _emit_line(self, line: str) -> None:
        if self.closed:
            raise ValueError(f"{self.path}: log is closed")
        self._fh.write(line + "\n")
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
