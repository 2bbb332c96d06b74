"""Bad NatNet addresses in a config: one line naming the key, never a traceback (issue 9, 15).

The form of every address is checked when the config loads; whether the server's name
resolves and the local interface exists is checked before the NatNet client starts (and
before waiting for the base), so `qbotd stop-base` never depends on the network.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from drivers.natnet.addresses import NatNetAddressError
from drivers.natnet.client import NatNetClient
from drivers.options import DriverOptionError
from qbotd.config import ConfigError, load_config, parse_config

# RFC 6761: .invalid never resolves; 192.0.2.0/24 (TEST-NET-1) is on no machine.
UNRESOLVABLE = "motive.invalid"
ABSENT_ADDRESS = "192.0.2.77"

FORM_ERRORS: list[tuple[dict[str, object], str]] = [
    ({"multicast_group": "300.1.1.1"}, "natnet.multicast_group: '300.1.1.1' is not an IPv4 address"),
    ({"multicast_group": "10.0.0.1"}, "natnet.multicast_group: '10.0.0.1' is not a multicast address"),
    ({"multicast_group": "eth0"}, "natnet.multicast_group: 'eth0' is not an IPv4 address"),
    ({"local_interface": "eth0"}, "natnet.local_interface: 'eth0' is not an IPv4 address"),
    ({"server": ""}, "natnet.server: '' is neither an IPv4 address nor a host name"),
    ({"server": "motive pc"}, "natnet.server: 'motive pc' is neither"),
    ({"server": "300.1.1.1"}, "natnet.server: '300.1.1.1' is neither"),
    ({"resync_frames": 1}, "natnet.resync_frames: must be in [2, 1000]"),
    ({"first_pose_timeout_s": -1.0}, "natnet.first_pose_timeout_s: must be >= 0"),
    ({"diagnosis_log_period_s": -1.0}, "natnet.diagnosis_log_period_s: must be >= 0"),
]
HOST_ERRORS: list[tuple[dict[str, object], str]] = [
    ({"server": UNRESOLVABLE}, f"natnet.server: cannot resolve '{UNRESOLVABLE}'"),
    ({"local_interface": ABSENT_ADDRESS},
     f"natnet.local_interface: no network interface of this machine has the address {ABSENT_ADDRESS}"),
]  # fmt: skip


def toml(natnet: dict[str, object], tmp_path: Path) -> Path:
    def value(v: object) -> str:
        return f'"{v}"' if isinstance(v, str) else str(v)

    lines = "".join(f"{k} = {value(v)}\n" for k, v in natnet.items())
    path = tmp_path / "robot.toml"
    # kobuki: a device that is not there, so a check that came too late would say so instead
    path.write_text(
        'pose_source = "natnet"\ndrive_sink = "kobuki"\n'
        f'[kobuki]\nport = "{tmp_path / "absent"}"\nconnect_timeout_s = 0.5\n'
        f"[natnet]\n{lines}[telemetry]\nenabled = false\n[recording]\nenabled = false\n"
    )
    return path


@pytest.mark.parametrize(("natnet", "message"), FORM_ERRORS)
def test_the_loader_rejects_malformed_natnet_values(
    natnet: dict[str, object], message: str, tmp_path: Path
) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config({"natnet": natnet})
    assert message in str(info.value)
    with pytest.raises(ConfigError, match="natnet."):
        load_config(toml(natnet, tmp_path))


@pytest.mark.parametrize(("natnet", "message"), HOST_ERRORS)
def test_the_host_check_rejects_what_this_machine_lacks(
    natnet: dict[str, object], message: str, tmp_path: Path
) -> None:
    config = load_config(toml(natnet, tmp_path))  # the form is fine
    with pytest.raises(DriverOptionError) as info:
        config.natnet.check_host("natnet")
    assert message in str(info.value)


def test_good_addresses_pass_both_checks(tmp_path: Path) -> None:
    config = load_config(toml({"server": "localhost", "local_interface": "127.0.0.1",
                               "multicast_group": "239.255.42.99"}, tmp_path))  # fmt: skip
    config.natnet.check_host("natnet")
    assert config.natnet.multicast_group == "239.255.42.99"


@pytest.mark.system
@pytest.mark.parametrize(("natnet", "message"), FORM_ERRORS[:5] + HOST_ERRORS)
def test_qbotd_run_says_one_line_naming_the_key(
    natnet: dict[str, object], message: str, tmp_path: Path
) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "run", "--config", str(toml(natnet, tmp_path))],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "Kobuki" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("qbotd run: ") and message in lines[0]


def test_the_client_raises_a_driver_error_for_an_unresolvable_server() -> None:
    with pytest.raises(NatNetAddressError, match=f"cannot resolve '{UNRESOLVABLE}'"):
        NatNetClient(UNRESOLVABLE)
