"""Raw MAVLink traffic of a flight as a .tlog (pymavlink's mavlogdump / MAVProxy read it).

Method: MAVSDK 4's C core can intercept every message it receives and every message it sends
(`mavsdk_subscribe_incoming_messages_json` / `..._outgoing_messages_json`, in libcmavsdk but
not wrapped by the Python binding, so it is called here through ctypes). Each message arrives
as (name, system id, component id, fields as JSON). The callback only appends a tuple to a
deque (it runs on MAVSDK's threads, and for outgoing setpoints on the control loop itself);
a writer thread re-encodes the messages with pymavlink's common dialect (MAVLink 2) and
appends `8-byte big-endian unix time in us + packet` records, the .tlog format.

So the file holds both directions (telemetry, acks, our setpoints and commands), with the
original field values; the bytes are a faithful re-encoding (sequence numbers are per-sender
counters of the re-encoder, not the originals; signing, if any, is not kept). Messages
pymavlink's common dialect does not know are counted and skipped.

The re-encoding (JSON parsing + pymavlink packing, ~1000 messages/s) runs in a child process:
in the flight process it measurably lengthened the control loop's latency tail (GIL), so the
flight process only appends tuples to a deque and ships them in batches through a pipe.
TlogWriter is the encoder (also usable in-process); TlogCapture is the flight-side capture.
"""

from __future__ import annotations

import ctypes
import json
import pickle
import subprocess
import sys
import threading
import time
from collections import deque
from pathlib import Path


def _num(v, ftype: str):
    """JSON value -> field value; JSON null is NaN for floats (MAVLink's "unset"), 0 for ints."""
    if ftype in ("float", "double"):
        return float("nan") if v is None else float(v)
    return 0 if v is None else int(v)


class TlogWriter:
    """Re-encodes queued (time, name, sysid, compid, fields JSON) records into a .tlog at `path`
    (runs in the encoder child process). attach() starts capturing a live link."""

    def __init__(self, path: str | Path) -> None:
        from pymavlink.dialects.v20 import common as mavlink2

        self.path = Path(path)
        self._m = mavlink2
        self._f = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._q: deque = deque()
        self._encoders: dict[tuple[int, int], object] = {}
        self._classes: dict[str, type | None] = {}
        self.written = 0
        self.skipped = 0

    @classmethod
    def attach(cls, link, path: str | Path) -> TlogCapture:
        """Start capturing the traffic of a connected MavsdkLink (encoded in a subprocess)."""
        return TlogCapture(link, path)

    # ------------------------------------------------------------------ encoding
    def _cls(self, name: str):
        if name not in self._classes:
            self._classes[name] = getattr(self._m, f"MAVLink_{name.lower()}_message", None)
        return self._classes[name]

    def _encoder(self, sysid: int, compid: int):
        key = (sysid, compid)
        enc = self._encoders.get(key)
        if enc is None:
            enc = self._m.MAVLink(None, srcSystem=sysid, srcComponent=compid)
            self._encoders[key] = enc
        return enc

    def encode(self, name: str, sysid: int, compid: int, fields_json: str) -> bytes | None:
        """One message -> MAVLink 2 packet bytes (None if unknown to the common dialect)."""
        if isinstance(name, bytes):
            name = name.decode("ascii", "replace")
        if isinstance(fields_json, bytes):
            fields_json = fields_json.decode("utf-8", "replace")
        cls = self._cls(name)
        if cls is None:
            return None
        fields = json.loads(fields_json) if fields_json else {}
        kwargs = {}
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        for fname, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
            alen = lengths[fname]
            v = fields.get(fname)
            if ftype == "char":
                kwargs[fname] = (v or "").encode("utf-8", "replace")[: max(alen, 1)]
            elif alen:
                seq = list(v) if isinstance(v, (list, tuple)) else []
                seq = (seq + [None] * alen)[:alen]
                kwargs[fname] = [_num(x, ftype) for x in seq]
            else:
                kwargs[fname] = _num(v, ftype)
        msg = cls(**kwargs)
        return msg.pack(self._encoder(sysid or 0, compid or 0))

    def _drain(self, max_items: int | None = None) -> None:
        n = 0
        while self._q and (max_items is None or n < max_items):
            t, name, sysid, compid, fj = self._q.popleft()
            n += 1
            try:
                pkt = self.encode(name, sysid, compid, fj)
            except Exception:  # noqa: BLE001 - a message we cannot re-encode is skipped
                pkt = None
            if pkt is None:
                self.skipped += 1
                continue
            self._f.write(int(t * 1e6).to_bytes(8, "big") + pkt)
            self.written += 1

    def close(self) -> None:
        """Write what is queued and close the file. Idempotent."""
        if not self._f.closed:
            self._drain()
            self._f.close()


def _encoder_main(path: str) -> None:
    """Child process (`python -c ...`, no multiprocessing, so scripts without a __main__ guard
    work): length-prefixed pickled batches on stdin -> .tlog; prints "written skipped"."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the flight process decides when to stop
    w = TlogWriter(path)
    inp = sys.stdin.buffer
    last_flush = time.monotonic()
    while True:
        head = inp.read(4)
        if len(head) < 4:
            break
        data = inp.read(int.from_bytes(head, "big"))
        w._q.extend(pickle.loads(data))
        w._drain()
        if time.monotonic() - last_flush > 1.0:
            w._f.flush()
            last_flush = time.monotonic()
    w._drain()
    w._f.close()
    print(w.written, w.skipped, flush=True)


class TlogCapture:
    """Flight side: MAVSDK's JSON intercepts -> deque -> batches to the encoder process."""

    def __init__(self, link, path: str | Path) -> None:
        from mavsdk.cmavsdk_loader import _cmavsdk_lib as lib
        from mavsdk.types import InterceptJsonCallback, MavsdkMessage

        self.path = Path(path)
        self.written = 0
        self.skipped = 0
        self._q: deque = deque()
        self._proc = subprocess.Popen(
            [sys.executable, "-c", "import sys; from offboard.app.tlog import _encoder_main; "
             "_encoder_main(sys.argv[1])", str(self.path)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._forward, name="tlog-forward", daemon=True)
        self._unsub: list = []
        self._cb_refs: list = []
        handle = link.mavsdk._mavsdk._handle
        own = (link.mavsdk._mavsdk, )  # keep the instance referenced while subscribed
        q = self._q
        for direction in ("incoming", "outgoing"):
            sub = getattr(lib, f"mavsdk_subscribe_{direction}_messages_json")
            unsub = getattr(lib, f"mavsdk_unsubscribe_{direction}_messages_json")
            sub.argtypes = [ctypes.c_void_p, InterceptJsonCallback, ctypes.c_void_p]
            sub.restype = ctypes.c_void_p
            unsub.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
            unsub.restype = None

            def on_msg(m: MavsdkMessage, _ud, q=q) -> int:
                q.append((time.time(), m.message_name, m.system_id, m.component_id,
                          m.fields_json))
                return 1  # 1 = let the message through (0 would drop it)

            cb = InterceptJsonCallback(on_msg)
            self._cb_refs.append(cb)
            h = sub(handle, cb, None)
            self._unsub.append((unsub, handle, h, own))
        self._thread.start()

    def _ship(self) -> None:
        q = self._q
        batch = [q.popleft() for _ in range(len(q))]
        if batch:
            data = pickle.dumps(batch, protocol=pickle.HIGHEST_PROTOCOL)
            try:
                self._proc.stdin.write(len(data).to_bytes(4, "big") + data)
                self._proc.stdin.flush()
            except (BrokenPipeError, OSError, ValueError):
                pass

    def _forward(self) -> None:
        while not self._stop.wait(0.25):
            self._ship()

    def close(self) -> None:
        """Stop capturing, let the encoder write everything, collect its counts. Idempotent."""
        for unsub, handle, h, _own in self._unsub:
            try:
                unsub(handle, h)
            except Exception:  # noqa: BLE001
                pass
        self._unsub.clear()
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._ship()
        try:
            out, _ = self._proc.communicate(timeout=30.0)  # closes stdin: the child finishes
            self.written, self.skipped = (int(x) for x in out.split()[:2])
        except (subprocess.TimeoutExpired, ValueError, OSError):
            self._proc.kill()
