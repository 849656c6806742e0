"""The serial bridge (tools/serial_bridge.py) carries at most baud/10 bytes/s each way, drops
whole frames when a side sends faster, and corrupts bytes when asked. No vehicle: a UDP socket
plays the vehicle, the pseudo-terminal is opened as the app would."""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
import tty

import pytest

from sim.vehicle import free_udp_port
from tools.serial_bridge import LineOptions, SerialBridge, split_frames

BAUD = 57600  # 5760 B/s: a 2 s measurement carries ~11.5 kB
FRAME = bytes([0xFD, 28, 0, 0, 0, 1, 1, 30, 0, 0]) + bytes(range(28)) + b"\x12\x34"  # 40 B


def _open_app(path: str) -> int:
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd)
    return fd


def _read_all(fd: int) -> bytes:
    out = b""
    while True:
        try:
            chunk = os.read(fd, 65536)
        except BlockingIOError:
            return out
        if not chunk:
            return out
        out += chunk


@pytest.fixture
def bridge():
    port = free_udp_port()
    b = SerialBridge(LineOptions(BAUD, seed=1), udp_port=port).start()
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    vehicle.settimeout(0.01)
    yield b, vehicle, port
    vehicle.close()
    b.stop()


def test_downlink_is_limited_to_the_line_and_drops_whole_frames(bridge):
    b, vehicle, port = bridge
    app = _open_app(b.app_path)
    got = b""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 2.0:  # offer 2x the line: 288 frames/s of 40 B
        vehicle.sendto(FRAME, ("127.0.0.1", port))
        time.sleep(1 / 288)
        got += _read_all(app)
    dt = time.perf_counter() - t0
    got += _read_all(app)
    os.close(app)
    rate = len(got) / dt
    line = BAUD / 10
    # the fifo (4096 B) delivered at the start adds up to 4096 / 2 s above the line rate
    assert 0.85 * line < rate < line + 4096 / dt + 0.05 * line, rate
    assert b.stats.down.datagrams_dropped > 0
    frames = split_frames(bytearray(got))
    assert frames and all(f == FRAME for f in frames)  # whole frames only, none cut


def test_uplink_is_limited_to_the_line_and_reframed_as_datagrams(bridge):
    b, vehicle, port = bridge
    vehicle.sendto(FRAME, ("127.0.0.1", port))  # the bridge learns the vehicle's address
    time.sleep(0.1)
    app = _open_app(b.app_path)
    _read_all(app)
    stop = threading.Event()

    def writer():  # 3x the line (432 frames/s), as a sender that ignores the baud
        while not stop.is_set():
            with contextlib.suppress(BlockingIOError):
                os.write(app, FRAME * 4)
            time.sleep(4 / 432)

    th = threading.Thread(target=writer, daemon=True)
    th.start()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 2.0:
        try:
            dg = vehicle.recv(65536)
        except TimeoutError:
            continue
        assert dg == FRAME  # one frame per datagram, as the bundled vehicle parses them
        n += 1
    stop.set()
    th.join()
    dt = time.perf_counter() - t0
    os.close(app)
    rate = n * len(FRAME) / dt
    assert 0.85 * BAUD / 10 < rate < 1.05 * BAUD / 10 + 4096 / dt, rate


def test_byte_errors_corrupt_bytes_at_the_asked_rate():
    port = free_udp_port()
    b = SerialBridge(LineOptions(921600, byte_error=0.01, seed=2), udp_port=port).start()
    try:
        vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        app = _open_app(b.app_path)
        for _ in range(500):
            vehicle.sendto(FRAME, ("127.0.0.1", port))
            time.sleep(0.0005)
        time.sleep(0.3)
        got = _read_all(app)
        os.close(app)
        vehicle.close()
    finally:
        b.stop()
    sent = FRAME * (len(got) // len(FRAME))
    wrong = sum(x != y for x, y in zip(got, sent, strict=False))
    assert len(got) > 10_000
    assert 0.005 * len(got) < wrong <= b.stats.down.byte_errors < 0.02 * len(got)


def test_bad_options_are_one_line_errors():
    with pytest.raises(ValueError, match="--baud"):
        LineOptions(baud=10).validate()
    with pytest.raises(ValueError, match="--byte-error"):
        LineOptions(byte_error=2.0).validate()
