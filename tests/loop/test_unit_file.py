"""deploy/qbotd.service: the settings the daemon's lifecycle relies on, parsed from the file."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

UNIT = Path(__file__).resolve().parents[2] / "deploy" / "qbotd.service"
CONFIG = "/etc/qbotd/qbotd.toml"


def parse_unit(text: str) -> dict[str, dict[str, list[str]]]:
    """Sections to key to every value given (systemd allows repeated keys)."""
    sections: dict[str, dict[str, list[str]]] = {}
    current: dict[str, list[str]] | None = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith(("#", ";")):
            continue
        header = re.fullmatch(r"\[(\w+)\]", line)
        if header:
            current = sections.setdefault(header.group(1), {})
            continue
        assert current is not None, f"setting outside a section: {line!r}"
        key, sep, value = line.partition("=")
        assert sep, f"not a key=value line: {line!r}"
        current.setdefault(key.strip(), []).append(value.strip())
    return sections


def seconds(value: str) -> float:
    match = re.fullmatch(r"(\d+(?:\.\d+)?)(ms|s|min)?", value)
    assert match, f"not a simple time span: {value!r}"
    scale = {"ms": 1e-3, "s": 1.0, "min": 60.0, None: 1.0}[match.group(2)]
    return float(match.group(1)) * scale


@pytest.fixture(scope="module")
def unit() -> dict[str, dict[str, list[str]]]:
    return parse_unit(UNIT.read_text())


def one(unit: dict[str, dict[str, list[str]]], section: str, key: str) -> str:
    values = unit[section].get(key, [])
    assert len(values) == 1, f"[{section}] {key} must be set once, got {values}"
    return values[0]


def test_notify_and_watchdog(unit: dict[str, dict[str, list[str]]]) -> None:
    assert one(unit, "Service", "Type") == "notify"
    assert one(unit, "Service", "NotifyAccess") == "main"
    assert 0.5 <= seconds(one(unit, "Service", "WatchdogSec")) <= 10.0


def test_run_and_stop_base_use_the_same_config(unit: dict[str, dict[str, list[str]]]) -> None:
    start = one(unit, "Service", "ExecStart")
    stop_post = one(unit, "Service", "ExecStopPost")
    assert re.fullmatch(rf"/usr/bin/env qbotd run --config {re.escape(CONFIG)}", start)
    # No "-" prefix: a failed stop must mark the unit failed.
    assert re.fullmatch(rf"/usr/bin/env qbotd stop-base --config {re.escape(CONFIG)}", stop_post)


def test_restart_policy_and_limits(unit: dict[str, dict[str, list[str]]]) -> None:
    assert one(unit, "Service", "Restart") == "on-failure"
    assert seconds(one(unit, "Service", "RestartSec")) >= 1.0
    assert int(one(unit, "Unit", "StartLimitBurst")) >= 1
    assert seconds(one(unit, "Unit", "StartLimitIntervalSec")) > 0.0
    # The daemon exits within 1 s of SIGTERM; leave margin before SIGKILL.
    assert 2.0 <= seconds(one(unit, "Service", "TimeoutStopSec")) <= 30.0


def test_user_reaches_the_serial_device(unit: dict[str, dict[str, list[str]]]) -> None:
    service = unit["Service"]
    assert one(unit, "Service", "User") not in ("root", "0")
    assert "dialout" in " ".join(service["SupplementaryGroups"]).split()
    allowed = service["DeviceAllow"]
    assert "/dev/kobuki rw" in allowed and "char-ttyUSB rw" in allowed
    assert service.get("PrivateDevices", ["no"]) == ["no"]
    assert "PrivateUsers" not in service  # breaks the dialout group mapping


def test_hardening_and_real_time_limits(unit: dict[str, dict[str, list[str]]]) -> None:
    assert one(unit, "Service", "ProtectSystem") == "strict"
    for key in ("ProtectHome", "PrivateTmp", "NoNewPrivileges"):
        assert one(unit, "Service", key) == "yes", key
    assert one(unit, "Service", "LimitMEMLOCK") == "infinity"
    assert int(one(unit, "Service", "LimitRTPRIO")) >= 50
    assert one(unit, "Service", "RestrictRealtime") == "no"
    families = one(unit, "Service", "RestrictAddressFamilies").split()
    assert "AF_UNIX" in families  # the notify socket


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="no systemd-analyze")
def test_systemd_accepts_it_and_rates_it_well(tmp_path: Path) -> None:
    copy = tmp_path / "qbotd.service"
    copy.write_text(UNIT.read_text())
    verify = subprocess.run(
        ["systemd-analyze", "verify", str(copy)], capture_output=True, text=True, timeout=60
    )
    assert verify.returncode == 0, verify.stderr
    security = subprocess.run(
        ["systemd-analyze", "security", "--offline=yes", "--threshold=30", "--no-pager", str(copy)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    if "--offline" in security.stderr and "unrecognized" in security.stderr:
        pytest.skip("systemd-analyze too old for --offline")
    assert security.returncode == 0, security.stdout[-2000:]
