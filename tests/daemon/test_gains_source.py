"""[gains] source: the table's networks in the loop through the real processes (qbotd
simulate, qbotd sim, qbotd compare-gains), a table switch, and every refusal in one line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gains import GainTable
from gains.nntable import NetworkGainTable
from qbotd.config import Config, ConfigError
from qbotd.control.table_load import open_gains
from qbotd.control.table_source import open_table
from qbotd.telemetry import LoadCommand
from qbotd.telemetry.glue import CommandBridge
from tests.telemetry.test_command_limits import Replies
from tests.telemetry.test_stale_commands import make_daemon

TABLES = Path(__file__).resolve().parents[2] / "gains" / "tables"
NETWORK = {"gains": {"source": "network"}}


def qbotd(*args: str, timeout: float = 90) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "qbotd", *args], capture_output=True, text=True, timeout=timeout
    )


def write_config(path: Path, source: str = "network", network: str | None = None) -> Path:
    text = f'[gains]\nsource = "{source}"\n'
    if network is not None:
        text += f'network = "{network}"\n'
    path.write_text(text)
    return path


def test_simulate_with_the_networks_settles_like_the_table(tmp_path: Path) -> None:
    """Default circle: the table settles at 3.61 s, its networks (0.16 % of range) too."""
    table = qbotd("simulate", "--table", "builtin:circle_r0.5_T9", "--json")
    config = write_config(tmp_path / "n.toml")
    net = qbotd("simulate", "--table", "builtin:circle_r0.5_T9", "--config", str(config), "--json")
    assert table.returncode == 0 and net.returncode == 0, net.stderr
    a, b = json.loads(table.stdout), json.loads(net.stdout)
    assert abs(a["settle_time_s"] - b["settle_time_s"]) <= 0.05
    assert a["rms_position_error_m"] != b["rms_position_error_m"]  # the networks did run
    assert abs(a["rms_position_error_m"] - b["rms_position_error_m"]) < 1e-4


def test_compare_gains_prints_both_sides(tmp_path: Path) -> None:
    proc = qbotd("compare-gains", "--table", "builtin:circle_r0.5_T9", "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    for side in ("table", "network"):
        assert report[side]["mode"] == "finished" and report["gains_at_us"][side] > 0.0
        assert {"settle_time_s", "rms_position_error_m", "max_position_error_m"} <= set(report[side])
        assert "final_position_error_m" in report[side]
    assert abs(report["table"]["settle_time_s"] - report["network"]["settle_time_s"]) <= 0.05
    assert report["network_file"].endswith("circle_r0.5_T9.nn.npz")
    text = qbotd("compare-gains", "--table", "builtin:circle_r0.5_T9", "--network",
                 "builtin:circle_r0.5_T9", "--x0", "0.45,-0.02,1.5")  # fmt: skip
    assert text.returncode == 0, text.stderr
    assert "settle time (s)" in text.stdout and "gains_at (us per call)" in text.stdout
    assert "table" in text.stdout.splitlines()[0] and "network" in text.stdout.splitlines()[0]
    other = qbotd("compare-gains", "--table", "builtin:circle_r0.2_T3.6", "--network",
                  "builtin:circle_r0.5_T9")  # fmt: skip
    assert other.returncode == 2 and "gains.network" in other.stderr and other.stdout == ""
    assert "fitted to another table" in other.stderr and "Traceback" not in other.stderr
    helped = qbotd("compare-gains", "--help")
    assert helped.returncode == 0 and "--network" in helped.stdout and "side by side" in helped.stdout


@pytest.mark.parametrize(
    ("table", "network", "message"),
    [
        ("alone.npz", None, "gains.network (default: the sibling of"),
        ("builtin:circle_r0.2_T3.6", "builtin:circle_r0.5_T9", "was fitted to another table"),
        ("builtin:circle_r0.5_T9", str(TABLES / "circle_r0.5_T9.npz"), "not a gain-network file"),
        ("builtin:circle_r0.5_T9", "absent.nn.npz", "gains.network: no network file"),
        ("builtin:circle_r0.5_T9", "fifo", "is a FIFO, not a regular file"),
    ],
    ids=["no-sibling", "other-table", "a-table", "absent", "fifo"],
)
def test_a_bad_network_is_one_line_naming_the_key(
    tmp_path: Path, table: str, network: str | None, message: str
) -> None:
    if network == "fifo":
        os.mkfifo(tmp_path / "fifo")
    if table == "alone.npz":  # a table with no network beside it
        table = str(tmp_path / table)
        Path(table).write_bytes((TABLES / "circle_r0.5_T9.npz").read_bytes())
    config = write_config(tmp_path / "n.toml", network=network)
    began = time.monotonic()
    proc = qbotd("simulate", "--table", table, "--config", str(config))
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert "gains.network" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert time.monotonic() - began < 30.0  # a FIFO is never opened
    if network is None:  # qbotd sim refuses before the world simulator starts
        proc = qbotd("sim", "--table", table, "--config", str(config), "--no-record")
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr


@pytest.mark.timing
def test_sim_runs_with_the_networks(tmp_path: Path) -> None:
    """Real time through the world simulator: beside the other helpers' load (load average
    4.8 on 2 cores) one run in four faulted with "feedback silent for 101 ms", as any sim."""
    config = write_config(tmp_path / "n.toml")
    proc = qbotd("sim", "--duration", "2", "--no-telemetry", "--no-record",
                 "--config", str(config))  # fmt: skip  (no --json: it silences the log)
    assert proc.returncode == 0, proc.stderr
    assert "from its networks in" in proc.stderr and "circle_r0.5_T9.nn.npz" in proc.stderr
    assert any(line.split() == ["mode", "finished"] for line in proc.stdout.splitlines())


def test_every_key_has_its_effect(tmp_path: Path) -> None:
    table = open_gains("builtin:circle_r0.5_T9", Config())
    assert type(table) is GainTable  # source = "table" is the default
    ignored = Config().replace(gains__network="absent.nn.npz")  # only read for "network"
    assert type(open_gains("builtin:circle_r0.5_T9", ignored)) is GainTable
    sibling = open_gains("builtin:circle_r0.5_T9", Config().replace(gains__source="network"))
    assert isinstance(sibling, NetworkGainTable)
    copy = tmp_path / "elsewhere.nn.npz"
    copy.write_bytes((TABLES / "circle_r0.5_T9.nn.npz").read_bytes())
    named = Config().replace(gains__source="network", gains__network="elsewhere.nn.npz")
    named = named.replace(base_dir=str(tmp_path))  # relative to the config file
    chosen = open_gains("builtin:circle_r0.5_T9", named)
    assert isinstance(chosen, NetworkGainTable)
    assert chosen.network.params.tobytes() == sibling.network.params.tobytes()
    with pytest.raises(ConfigError, match="gains.network: no network file"):
        open_gains("builtin:circle_r0.5_T9", named.replace(base_dir=str(tmp_path / "x")))


def test_a_table_switch_uses_the_new_tables_networks_or_refuses(tmp_path: Path) -> None:
    start = open_table("builtin:circle_r0.5_T9")
    alone = tmp_path / "alone.npz"  # a table with no network beside it
    alone.write_bytes((TABLES / "circle_r0.5_T9.npz").read_bytes())
    daemon, _, _, _ = make_daemon(start, gains__source="network")
    bridge = CommandBridge(daemon, daemon.config)
    try:
        replies = Replies()
        bridge.accept(LoadCommand("builtin:circle_r0.5_T18"), replies)
        bridge.accept(LoadCommand(str(alone)), replies)
        deadline = time.monotonic() + 10.0
        while len(replies.got) < 2 and time.monotonic() < deadline:
            daemon.tick(0.0)  # the loop applies the load
            time.sleep(0.005)
        first, second = replies.got
        assert first.ok, first
        kept = daemon.table
        assert isinstance(kept, NetworkGainTable) and kept.network.duration_s == 54.0
        assert "circle_r0.5_T18.npz" in kept.network.meta["command"]  # T18's own networks
        assert not second.ok and "gains.network" in (second.error or ""), second
        assert "alone.nn.npz" in (second.error or "")
        assert daemon.table is kept  # a refused switch keeps the running table
    finally:
        bridge.close()
