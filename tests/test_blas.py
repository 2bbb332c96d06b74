"""Each package gives its process one BLAS thread before numpy loads, unless the user chose.

Real fresh interpreters: OpenBLAS reads its setting once, when numpy loads it, so only a new
process shows the effect. The thread count comes from /proc (Linux).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs /proc")

PROBE = "import {package}, numpy, os; print(os.environ['OPENBLAS_NUM_THREADS'], len(os.listdir('/proc/self/task')))"


def probe(package: str, preset: str | None) -> tuple[str, int]:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if preset is not None:
        env["OPENBLAS_NUM_THREADS"] = preset
    done = subprocess.run([sys.executable, "-c", PROBE.format(package=package)],
                          capture_output=True, text=True, env=env, timeout=60, check=True)  # fmt: skip
    value, threads = done.stdout.split()
    return value, int(threads)


@pytest.mark.parametrize("package", ["qbotd", "drivers", "gains"])
def test_importing_a_package_first_gives_numpy_one_thread(package: str) -> None:
    assert probe(package, None) == ("1", 1)


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="two BLAS threads need two cores")
def test_a_value_the_user_set_is_kept() -> None:
    assert probe("qbotd", "2") == ("2", 2)
