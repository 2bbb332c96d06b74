"""NatNet test helpers: vectors, seeded random content, free ports, simulator processes."""

from __future__ import annotations

import ctypes
import json
import random
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from drivers.natnet.frame import (
    AnalogDevice,
    Asset,
    FrameOfData,
    LabeledMarker,
    MarkerSet,
    RigidBody,
    Skeleton,
)
from drivers.natnet.protocol import NatNetVersion

# Real Motive packets, copied verbatim with their README (sources and licences) and decodes.
VECTORS = Path(__file__).resolve().parent / "vectors"


def vector_version(name: str) -> NatNetVersion:
    """The bitstream version of a vector file."""
    for motive, version in (("1.5.0", (2, 5)), ("1.7.2", (2, 7)), ("1.9.0", (2, 9))):
        if motive in name:
            return NatNetVersion(*version)
    return NatNetVersion(3, 0)


@pytest.fixture(scope="session")
def reference() -> dict[str, Any]:
    data: dict[str, Any] = json.loads((VECTORS / "decoded_reference.json").read_text())
    return data


def f32(value: float) -> float:
    """Round to the nearest float32, so values survive the wire unchanged."""
    result: float = struct.unpack("<f", struct.pack("<f", value))[0]
    return result


class RandomContent:
    """Seeded random frames valid for a given version (fields it lacks left at defaults)."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)

    def num(self) -> float:
        return f32(self.rng.uniform(-10.0, 10.0))

    def vec3(self) -> tuple[float, float, float]:
        return (self.num(), self.num(), self.num())

    def name(self) -> str:
        return "".join(self.rng.choice("abcXYZ_09 é") for _ in range(self.rng.randint(0, 12)))

    def body(self, v: NatNetVersion) -> RigidBody:
        r = self.rng
        n = r.randint(0, 3) if not v.at_least(3, 0) else 0
        return RigidBody(
            r.randint(-(2**31), 2**31 - 1),
            self.vec3(),
            (self.num(), self.num(), self.num(), self.num()),
            self.num(),
            r.randint(-(2**15), 2**15 - 1) if v.at_least(2, 6) else None,
            tuple(self.vec3() for _ in range(n)),
            tuple(r.randint(0, 99) for _ in range(n)),
            tuple(self.num() for _ in range(n)),
        )

    def marker(self, v: NatNetVersion) -> LabeledMarker:
        r = self.rng
        return LabeledMarker(
            r.randint(0, 2**31 - 1),
            self.vec3(),
            self.num(),
            r.randint(0, 255) if v.at_least(2, 6) else None,
            self.num() if v.at_least(3, 0) else None,
        )

    def analog(self) -> AnalogDevice:
        r = self.rng
        return AnalogDevice(
            r.randint(0, 9),
            tuple(
                tuple(self.num() for _ in range(r.randint(0, 3))) for _ in range(r.randint(0, 3))
            ),
        )

    def frame(self, v: NatNetVersion) -> FrameOfData:
        r = self.rng

        def few() -> int:
            return r.randint(0, 3)

        ts: float | None = None
        if v.at_least(2, 7):
            ts = r.uniform(0, 1e5)
        elif v.at_least(2, 6):
            ts = f32(r.uniform(0, 1e5))

        def ticks() -> int | None:
            return r.randint(0, 2**64 - 1) if v.at_least(3, 0) else None

        return FrameOfData(
            frame_number=r.randint(-(2**31), 2**31 - 1),
            marker_sets=tuple(
                MarkerSet(self.name(), tuple(self.vec3() for _ in range(few())))
                for _ in range(few())
            ),
            unlabeled_markers=tuple(self.vec3() for _ in range(few())),
            rigid_bodies=tuple(self.body(v) for _ in range(few())),
            skeletons=tuple(
                Skeleton(r.randint(0, 9), tuple(self.body(v) for _ in range(few())))
                for _ in range(r.randint(0, 2))
            ),
            assets=tuple(
                Asset(
                    r.randint(0, 9),
                    tuple(self.body(v) for _ in range(few())),
                    tuple(self.marker(v) for _ in range(few())),
                )
                for _ in range(r.randint(0, 2))
            )
            if v.at_least(4, 1)
            else (),
            labeled_markers=tuple(self.marker(v) for _ in range(few())),
            force_plates=tuple(self.analog() for _ in range(few())) if v.at_least(2, 9) else (),
            devices=tuple(self.analog() for _ in range(few())) if v.at_least(2, 11) else (),
            latency=self.num() if not v.at_least(3, 0) else None,
            timecode=r.randint(0, 2**32 - 1),
            timecode_subframe=r.randint(0, 2**32 - 1),
            timestamp_s=ts,
            mid_exposure_ticks=ticks(),
            data_received_ticks=ticks(),
            transmit_ticks=ticks(),
            precision_s=r.randint(0, 2**32 - 1) if v.at_least(4, 1) else None,
            precision_fraction=r.randint(0, 2**32 - 1) if v.at_least(4, 1) else None,
            params=r.randint(-(2**15), 2**15 - 1) if v.at_least(2, 6) else None,
            version=v,
        )


def free_udp_port() -> int:
    """A UDP port that was free a moment ago on loopback."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def wait_until(predicate: Callable[[], object], timeout_s: float = 5.0, period_s: float = 0.01) -> bool:
    """Poll ``predicate`` until it is true or the timeout passes (bounded)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period_s)
    return bool(predicate())


def send_holding_the_gil(sock: socket.socket, packet: bytes, to: tuple[str, int], n: int,
                         *, then_keep_s: float = 0.0) -> None:  # fmt: skip
    """``n`` datagrams through libc with the GIL held (``ctypes.PyDLL``, switch interval
    1 s): the client's receive thread cannot read before all of them are queued, nor for
    ``then_keep_s`` after (a sleep in C, the GIL still held)."""
    libc = ctypes.PyDLL(None)
    address = (struct.pack("=H", socket.AF_INET) + struct.pack(">H", to[1])
               + socket.inet_aton(to[0]) + bytes(8))  # fmt: skip
    previous = sys.getswitchinterval()
    sys.setswitchinterval(1.0)
    try:
        for _ in range(n):
            libc.sendto(sock.fileno(), packet, len(packet), 0, address, len(address))
        if then_keep_s > 0.0:
            libc.usleep(int(then_keep_s * 1e6))
    finally:
        sys.setswitchinterval(previous)


class SimProcess:
    """``python -m drivers.natnet.sim`` in a child process, up to its READY line."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "drivers.natnet.sim", *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert self.proc.stdout is not None
        self.ready = self.proc.stdout.readline().strip()
        assert self.ready.startswith("READY "), (
            self.ready,
            self.proc.stderr.read() if self.proc.stderr else "",
        )
        fields = dict(item.split("=", 1) for item in self.ready.split()[1:])
        self.command_port = int(fields["command"].rsplit(":", 1)[1])
        self.fields = fields

    def send(self, line: str) -> str:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline().strip()

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            return self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait(timeout=5)


@pytest.fixture
def sim_process() -> Iterator[Callable[..., SimProcess]]:
    started: list[SimProcess] = []

    def start(*args: str) -> SimProcess:
        sim = SimProcess(*args)
        started.append(sim)
        return sim

    yield start
    for sim in started:
        sim.stop()
