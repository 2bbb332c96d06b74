"""NamedThread names its OS thread (Linux), so per-thread profiles can tell threads apart."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

import pytest

from drivers.threads import NamedThread, set_os_thread_name


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and prctl are Linux")
def test_the_os_sees_the_thread_name_truncated_to_15_bytes() -> None:
    seen: list[str] = []
    ready = threading.Event()

    def body() -> None:
        native = threading.get_native_id()
        seen.append(Path(f"/proc/self/task/{native}/comm").read_text().strip())
        ready.set()

    thread = NamedThread(target=body, name="qbotd-recordings-extra", daemon=True)
    thread.start()
    assert ready.wait(5.0)
    thread.join(5.0)
    assert seen == ["qbotd-recording"]


def test_set_os_thread_name_reports_support() -> None:
    assert set_os_thread_name(threading.current_thread().name) is sys.platform.startswith("linux")
