"""Shared fixtures for the Kobuki tests: real vectors, a simulated firmware on a real pty."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.firmware import KobukiFirmware
from drivers.plant import DiffDrivePlant, PlantParams

# A copy of the shared kobuki_vectors (real packets from public repositories; see its README).
VECTORS = Path(__file__).resolve().parent / "vectors"


@pytest.fixture(scope="session")
def vectors_dir() -> Path:
    return VECTORS


@pytest.fixture(scope="session")
def reference(vectors_dir: Path) -> dict[str, list[dict[str, Any]]]:
    data: dict[str, list[dict[str, Any]]] = json.loads(
        (vectors_dir / "decoded_reference.json").read_text()
    )
    return data


def wait_for(predicate: Callable[[], bool], timeout_s: float, step_s: float = 0.005) -> bool:
    """Poll ``predicate`` until true or ``timeout_s`` passes (bounded)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step_s)
    return predicate()


@pytest.fixture
def plant() -> DiffDrivePlant:
    return DiffDrivePlant(PlantParams())


@pytest.fixture
def firmware(plant: DiffDrivePlant, tmp_path: Path) -> Iterator[KobukiFirmware]:
    fw = KobukiFirmware(plant, link_path=tmp_path / "kobuki", seed=7)
    fw.start()
    yield fw
    fw.stop()


@pytest.fixture
def link(firmware: KobukiFirmware, tmp_path: Path) -> str:
    return str(tmp_path / "kobuki")


@pytest.fixture
def base(link: str) -> Iterator[KobukiBase]:
    driver = KobukiBase.from_url(link)
    assert driver.wait_online(3.0), driver.health()
    yield driver
    driver.close()
