"""What the Kobuki link adds to the actuation latency, measured on the real parts: the
driver (KobukiBase) writing to the simulated firmware on a pty inside the world simulator,
from ``command()`` to the firmware driving the plant's wheels with that command."""

from __future__ import annotations

import random
import statistics
import threading
import time
from pathlib import Path

from drivers.hal import DriveCommand
from drivers.kobuki.driver import KobukiBase
from drivers.sim.world import WorldParams, WorldSim


def link_delays_s(directory: Path, kobuki_latency_s: float, count: int = 40) -> list[float]:
    """From ``command()`` to the plant's wheels taking it, for ``count`` alternating steps
    sent at random phases of the firmware's 20 ms tick (about 0.17 s apart)."""
    world = WorldSim(WorldParams(link_path=str(directory / "kobuki"),
                                 kobuki_latency_s=kobuki_latency_s))  # fmt: skip
    driven: list[tuple[float, float]] = []
    lock = threading.Lock()
    command_wheels = world.plant.command_wheels

    def observe(left_mps: float, right_mps: float) -> None:  # the firmware's call, timed
        with lock:
            driven.append((time.monotonic(), left_mps))
        command_wheels(left_mps, right_mps)

    # an observer around the real method (the plant still drives the wheels), not a fake
    world.plant.command_wheels = observe  # type: ignore[method-assign]
    sent: list[tuple[float, float]] = []
    rng = random.Random(1)
    with world:
        base = KobukiBase.from_url(str(world.device_path))
        try:
            deadline = time.monotonic() + 10.0
            while not base.health().online and time.monotonic() < deadline:
                time.sleep(0.01)
            for i in range(count):
                v = 0.1 if i % 2 == 0 else 0.2
                time.sleep(0.16 + 0.02 * rng.random())
                sent.append((time.monotonic(), v))
                base.command(DriveCommand(v, 0.0))
            time.sleep(kobuki_latency_s + 0.2)
        finally:
            base.close()
    with lock:
        seen = list(driven)
    delays = []
    for stamp, v in sent:
        hits = [t for t, left in seen if t >= stamp and abs(left - v) < 1e-3]
        if hits:
            delays.append(hits[0] - stamp)
    return delays


def link_latency_s(directory: Path, kobuki_latency_s: float) -> float:
    """The mean of :func:`link_delays_s` minus the configured firmware latency."""
    return statistics.mean(link_delays_s(directory, kobuki_latency_s)) - kobuki_latency_s
