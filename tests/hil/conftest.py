"""Hardware-in-the-loop fixtures: the world simulator in-process, and the service on a thread.

The daemon talks to the simulators only through bytes: Kobuki frames over a real
pseudo-terminal and NatNet over UDP on 127.0.0.1.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from drivers.hal import Pose2D
from drivers.sim.world import WorldParams, WorldSim
from qbotd.config import Config, DriversSection
from qbotd.control.table_source import open_table
from qbotd.runtime.service import Service, ServiceResult
from tests.daemon.conftest import Capture


def hil_config(world: WorldSim, **changes: object) -> Config:
    """The daemon config for an in-process world: real drivers, no zenoh, no recording."""
    base = Config()
    config = dataclasses.replace(
        base,
        drivers=DriversSection.of(base="kobuki:", pose="natnet:"),
        kobuki=dataclasses.replace(base.kobuki, port=world.params.link_path, connect_timeout_s=5.0),
        natnet=dataclasses.replace(base.natnet, command_port=world.command_port, data_port=0),
        telemetry=dataclasses.replace(base.telemetry, enabled=False),
        recording=dataclasses.replace(base.recording, enabled=False),
        run=dataclasses.replace(base.run, autostart=True),
        # A shared 2-core CI machine can stall a process for a couple of hundred ms; the
        # 100 ms default is exercised on its own in test_silent_base_faults_after_100_ms.
        safety=dataclasses.replace(base.safety, feedback_timeout_s=0.3),
    )
    return config.replace(**changes) if changes else config


class Hil:
    """A world simulator and a service running against it on a background thread."""

    def __init__(self, tmp_path: Path, *, start_pose: Pose2D | None = None, **config: object) -> None:
        params = WorldParams(link_path=str(tmp_path / "kobuki"))
        if start_pose is not None:
            params = dataclasses.replace(params, start_pose=start_pose)
        self.world = WorldSim(params)
        self.world.start()
        self.capture = Capture()
        self.service = Service(
            hil_config(self.world, **config),
            open_table("builtin:circle_r0.5_T9"),
            table_name="builtin:circle_r0.5_T9",
            exit_after_run=True,
            install_signals=False,
            extra_outputs=[self.capture],
        )
        self.result: ServiceResult | None = None
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            self.result = self.service.run()
        except BaseException as exc:  # noqa: BLE001 - reported to the test
            self.error = exc

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.005)
        return False

    def mode(self) -> str:
        ticks = self.capture.ticks
        return ticks[-1].mode if ticks else "none"

    def finish(self, timeout_s: float = 40.0) -> ServiceResult:
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            self.service.request_stop()
            self._thread.join(5.0)
        if self.error is not None:
            raise self.error
        assert self.result is not None
        return self.result

    def close(self) -> None:
        self.service.request_stop()
        self._thread.join(10.0)
        self.world.stop()


@pytest.fixture
def hil(tmp_path: Path) -> Iterator[Callable[..., Hil]]:
    """Factory of Hil rigs, all closed at the end of the test."""
    rigs: list[Hil] = []

    def make(*, start_pose: Pose2D | None = None, **config: object) -> Hil:
        rig = Hil(tmp_path, start_pose=start_pose, **config)
        rigs.append(rig)
        return rig

    yield make
    for rig in rigs:
        rig.close()


