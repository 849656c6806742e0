"""A daemon thread that runs a tool's `_run` loop until `stop()` (the serial bridge, the second
autopilot of tools/wire_hostile.py)."""

from __future__ import annotations

import threading
from typing import Self


class BackgroundThread:
    """Subclasses define `_run(self)`, which returns once `self._stop` is set; `start()` runs
    it on a daemon thread named `name`, `stop()` sets the flag and waits up to 2 s for it."""

    def __init__(self, name: str) -> None:
        self._name = name
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _run(self) -> None:
        raise NotImplementedError

    def start(self) -> Self:
        self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
