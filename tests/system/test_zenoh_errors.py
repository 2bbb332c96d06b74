"""Every zenoh failure says what failed, through the real CLIs: a bad endpoint, a taken
address, a json5 syntax error, refused credentials, denied access, no daemon. And the
precedence of [telemetry] listen over a zenoh_config file's."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest

from qbotd.config import load_config
from tests.system.conftest import (
    DEPLOY_ZENOH,
    REPO,
    ROBOT,
    Spawn,
    client,
    client_when_up,
    free_port,
    plant_config,
    wait_status,
)
from tests.system.test_commands import lab_daemon_config
from tests.system.test_qbotctl import QBOTCTL

pytestmark = pytest.mark.system

BLAMES_ANOTHER_QBOTD = "is another qbotd listening there"


def qbotd(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "qbotd", *args], cwd=cwd, capture_output=True, text=True,
        timeout=60.0, check=False,
    )  # fmt: skip


def one_line_error(done: subprocess.CompletedProcess[str], code: int, *needles: str) -> str:
    assert done.returncode == code, (done.returncode, done.stderr[-2000:])
    assert "Traceback" not in done.stderr, done.stderr[-2000:]
    last = done.stderr.strip().splitlines()[-1]
    for needle in needles:
        assert needle in last, (needle, last)
    return last


def run_config(directory: Path, **telemetry: str) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    lines = ['pose_source = "plant"', 'drive_sink = "plant"', "[run]", "autostart = false",
             "[recording]", "enabled = false", "[telemetry]"]  # fmt: skip
    lines += [f"{key} = {value}" for key, value in telemetry.items()]
    path = directory / "qbotd.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_daemon_start_up_errors_name_what_failed(tmp_path: Path) -> None:
    done = qbotd("sim", "--zenoh-listen", "foo/bar", cwd=tmp_path)
    one_line_error(done, 2, "--zenoh-listen", "'foo/bar' is not a zenoh endpoint")
    done = qbotd("sim", "--zenoh-listen", "tcp/127.0.0.1:99999", cwd=tmp_path)
    one_line_error(done, 2, "--zenoh-listen", "port '99999'")

    bad_port = run_config(tmp_path / "port", listen='["tcp/127.0.0.1:70000"]')
    done = qbotd("run", "--config", str(bad_port), cwd=tmp_path)
    last = one_line_error(done, 2, "telemetry.listen", "port '70000'")
    assert BLAMES_ANOTHER_QBOTD not in last

    syntax = tmp_path / "syntax" / "broken.json5"
    syntax.parent.mkdir()
    syntax.write_text('{\n  mode: "peer",\n  listen: { endpoints: [ }\n}\n')
    config = run_config(syntax.parent, zenoh_config='"broken.json5"')
    done = qbotd("run", "--config", str(config), cwd=tmp_path)
    last = one_line_error(done, 1, "broken.json5", "json5 syntax error at 3:")
    assert BLAMES_ANOTHER_QBOTD not in last

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        config = run_config(tmp_path / "taken", listen=f'["tcp/127.0.0.1:{port}"]')
        done = qbotd("run", "--config", str(config), cwd=tmp_path)
    one_line_error(done, 1, f"tcp/127.0.0.1:{port}", "already in use", BLAMES_ANOTHER_QBOTD)


def qbotctl(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*QBOTCTL, "--timeout", "1", *args], capture_output=True, text=True,
                          timeout=30.0, check=False)  # fmt: skip


def test_qbotctl_says_what_failed(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    robot_dir = tmp_path / "robot"
    config = plant_config(robot_dir, port, zenoh_config=lab_daemon_config(robot_dir))
    spawn("run", "--config", str(config), name="lab")
    operator = DEPLOY_ZENOH / "operator.json5"
    with client_when_up(port, config_path=operator) as c:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)
    where = ["--connect", f"tcp/127.0.0.1:{port}"]
    wrong = tmp_path / "wrong.json5"
    wrong.write_text(operator.read_text().replace("CHANGE-ME-operator", "guess"))

    refused = "refused this zenoh session: wrong or missing credentials"
    one_line_error(qbotctl("--config", str(wrong), *where, "stop"), 1, refused)
    one_line_error(qbotctl(*where, "stop"), 1, refused)  # no credentials at all
    one_line_error(qbotctl(*where, "list"), 1, refused)
    viewer = str(DEPLOY_ZENOH / "viewer.json5")
    one_line_error(qbotctl("--config", viewer, *where, "stop"), 1, "access denied", "cmd/stop")
    one_line_error(
        qbotctl("--config", str(operator), *where, "--id", "nobody", "stop"), 1,
        "no daemon with robot id 'nobody'",
    )  # fmt: skip
    one_line_error(qbotctl("--config", str(operator), "--connect", f"tcp/127.0.0.1:{free_port()}",
                           "stop"), 1, "nothing answers at tcp/127.0.0.1:")  # fmt: skip
    done = qbotctl("--config", str(operator), *where, "stop")
    assert done.returncode == 0 and "stop: ok" in done.stdout, done


def test_the_shipped_config_leaves_listen_to_the_zenoh_config() -> None:
    telemetry = load_config(REPO / "deploy" / "qbotd.toml").telemetry
    assert telemetry.listen == () and telemetry.connect == ()


def test_listen_precedence(spawn: Spawn, tmp_path: Path) -> None:
    """No [telemetry] listen: the zenoh_config file's listen; a listen set: that one."""
    file_port, own_port = free_port(), free_port()
    zenoh_file = tmp_path / "zenoh.json5"
    zenoh_file.write_text((DEPLOY_ZENOH / "peer.json5").read_text().replace("7447", str(file_port)))
    plain = run_config(tmp_path / "a", zenoh_config=f'"{zenoh_file}"')
    spawn("run", "--config", str(plain), name="file-listen")
    with client(file_port, timeout_s=3.0) as c:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)

    explicit = run_config(
        tmp_path / "b", zenoh_config=f'"{zenoh_file}"', listen=f'["tcp/127.0.0.1:{own_port}"]'
    )
    spawn("run", "--config", str(explicit), name="own-listen")
    with client(own_port, timeout_s=3.0) as c:
        assert wait_status(c, lambda s: s["mode"] == "idle", 30.0)["robot"] == ROBOT
