"""YAML loading with one-line, actionable errors.

Every loader in the project goes through `load_yaml` and `Section`, so a bad file always fails
the same way: ``ConfigError("config/gains/x.yaml: observer.eps3: expected a number > 0, got 'a'")``.
The CLI prints that line and exits 2, with no traceback.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import yaml

REPO_ROOT = Path(__file__).resolve().parent.parent
CONFIG_DIR = REPO_ROOT / "config"
MISSIONS_DIR = REPO_ROOT / "missions"


class ConfigError(ValueError):
    """A user-facing configuration error; str(e) is one line naming file, key and rule."""


def resolve(path: str | Path, default_dir: Path | None = None, suffix: str = ".yaml") -> Path:
    """Find a config file: as given, else by bare name inside default_dir (e.g. 'paper_hw')."""
    p = Path(path)
    if p.is_file():
        return p
    if default_dir is not None:
        for cand in (default_dir / p, default_dir / (str(p) + suffix)):
            if cand.is_file():
                return cand
    raise ConfigError(f"{path}: file not found")


def load_yaml(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{p}: file not found") from None
    except OSError as e:
        raise ConfigError(f"{p}: cannot read ({e.strerror})") from None
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{p}: not valid YAML{where}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping of keys at top level")
    return data


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads 1e-4 / 9.676e3 as floats (YAML 1.1 wants a dot and a sign)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+][0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)

_MISSING = object()


class Section:
    """A validated view of one YAML mapping. Read keys with typed getters, then call done()
    so unknown (misspelt) keys are reported instead of silently ignored."""

    def __init__(self, data: dict[str, Any], file: str | Path, prefix: str = "") -> None:
        if not isinstance(data, dict):
            raise ConfigError(f"{file}: {prefix.rstrip('.') or '<top>'}: expected a mapping")
        self.data = data
        self.file = str(file)
        self.prefix = prefix
        self._used: set[str] = set()

    @classmethod
    def from_file(cls, path: str | Path) -> Section:
        return cls(load_yaml(path), path)

    def key(self, k: str) -> str:
        return f"{self.prefix}{k}"

    def error(self, k: str, rule: str) -> ConfigError:
        return ConfigError(f"{self.file}: {self.key(k)}: {rule}")

    def has(self, k: str) -> bool:
        return k in self.data

    def raw(self, k: str, default: Any = _MISSING) -> Any:
        self._used.add(k)
        if k not in self.data:
            if default is _MISSING:
                raise self.error(k, "missing required key")
            return default
        return self.data[k]

    def number(
        self,
        k: str,
        default: Any = _MISSING,
        *,
        positive: bool = False,
        min: float | None = None,
        max: float | None = None,
        integer: bool = False,
    ) -> float:
        v = self.raw(k, default)
        return self._check_number(k, v, positive, min, max, integer)

    def _check_number(self, k, v, positive, lo, hi, integer):
        kind = "an integer" if integer else "a number"
        ok = isinstance(v, (int, float)) and not isinstance(v, bool)
        if integer and ok and float(v) != int(v):
            ok = False
        if not ok or not math.isfinite(float(v)):
            raise self.error(k, f"expected {kind}, got {v!r}")
        if positive and not v > 0:
            raise self.error(k, f"expected {kind} > 0, got {v!r}")
        if lo is not None and v < lo:
            raise self.error(k, f"expected {kind} >= {lo}, got {v!r}")
        if hi is not None and v > hi:
            raise self.error(k, f"expected {kind} <= {hi}, got {v!r}")
        return int(v) if integer else float(v)

    def vector(
        self, k: str, n: int, default: Any = _MISSING, *, positive: bool = False
    ) -> list[float]:
        """A list of n numbers; a single number is broadcast to n entries."""
        v = self.raw(k, default)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * n
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise self.error(k, f"expected a list of {n} numbers, got {v!r}")
        return [self._check_number(f"{k}[{i}]", x, positive, None, None, False) for i, x in
                enumerate(v)]

    def string(self, k: str, default: Any = _MISSING, choices: Iterable[str] | None = None) -> str:
        v = self.raw(k, default)
        if not isinstance(v, str):
            raise self.error(k, f"expected a string, got {v!r}")
        if choices is not None:
            ch = list(choices)
            if v not in ch:
                raise self.error(k, f"expected one of {', '.join(ch)}, got {v!r}")
        return v

    def boolean(self, k: str, default: Any = _MISSING) -> bool:
        v = self.raw(k, default)
        if not isinstance(v, bool):
            raise self.error(k, f"expected true or false, got {v!r}")
        return v

    def section(self, k: str, default: Any = _MISSING) -> Section:
        v = self.raw(k, default)
        if not isinstance(v, dict):
            raise self.error(k, f"expected a mapping, got {v!r}")
        return Section(v, self.file, f"{self.key(k)}.")

    def sections(self, k: str) -> list[Section]:
        v = self.raw(k)
        if not isinstance(v, list) or not v:
            raise self.error(k, "expected a non-empty list")
        return [Section(item, self.file, f"{self.key(k)}[{i}].") if isinstance(item, dict)
                else _raise(self.error(f"{k}[{i}]", "expected a mapping")) for i, item in
                enumerate(v)]

    def check(self, k: str, ok: bool | Callable[[], bool], rule: str) -> None:
        if not (ok() if callable(ok) else ok):
            raise self.error(k, rule)

    def done(self) -> None:
        unknown = sorted(set(self.data) - self._used)
        if unknown:
            raise self.error(unknown[0], "unknown key (misspelt?)")


def _raise(e: Exception):
    raise e


def hurwitz(coeffs: list[float]) -> bool:
    """True if the monic polynomial s^n + c[0] s^(n-1) + ... + c[n-1] has all roots in Re < 0."""
    import numpy as np

    roots = np.roots([1.0, *coeffs])
    return bool(np.all(roots.real < 0))
