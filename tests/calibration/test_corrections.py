"""Corrections per table: the thesis's Table 3 written down as it is (deploy/qbotd.toml), the
entry a table switch picks (by name first, then by radius, else [run]), in-process and
through a real ``qbotd run`` switched by ``qbotctl start --table``."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import rerun.chunk

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant
from drivers.plant_driver import PlantBase, PlantPoseSource
from qbotd.config import Config, ConfigError, CorrectionEntry, load_config, parse_config
from qbotd.config.corrections import correction_for
from qbotd.control.table_source import builtin_names, open_table
from qbotd.recording import has_footer
from qbotd.runtime.daemon import Daemon, Request
from tests.recording.support import wait_until
from tests.system.conftest import (
    Spawn,
    client_when_up,
    endpoint_of,
    free_port,
    plant_config,
    wait_status,
)

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
TABLE3 = {0.2: 0.675, 0.5: 0.83, 1.0: 0.875, 1.25: 0.90}  # the thesis's v corrections by r


def test_the_deploy_example_holds_table_3_with_every_field() -> None:
    config = load_config(DEPLOY / "qbotd.toml")
    for name in builtin_names():
        table = open_table(f"builtin:{name}")
        v, w, where = correction_for(config.corrections, config.run, table, f"builtin:{name}")
        if table.reference.kind != "circle":  # no radius, no entry: [run]'s
            assert (v, w, where) == (config.run.v_correction, config.run.omega_correction, "run")
            continue
        radius = table.reference.params()["radius_m"]
        assert (v, w) == (TABLE3[radius], 1.0) and where.startswith("corrections["), name
    entries = tomllib.loads((DEPLOY / "qbotd.toml").read_text())["corrections"]
    shown = set().union(*(set(e) for e in entries))
    assert shown == {f.name for f in dataclasses.fields(CorrectionEntry)}


def test_a_name_wins_over_a_radius_and_run_is_the_fallback() -> None:
    config = parse_config({
        "run": {"v_correction": 0.95, "omega_correction": 0.99},
        "corrections": [
            {"radius_min_m": 0.4, "radius_max_m": 0.6, "v_correction": 0.83},
            {"table": "circle_r0.5_T18", "v_correction": 0.8, "omega_correction": 1.05},
        ],
    })  # fmt: skip
    t9, t18 = open_table("builtin:circle_r0.5_T9"), open_table("builtin:circle_r0.5_T18")
    r1 = open_table("builtin:circle_r1.0_T18")
    pick = correction_for
    assert pick(config.corrections, config.run, t9, "builtin:circle_r0.5_T9")[:2] == (0.83, 1.0)
    for spec in ("builtin:circle_r0.5_T18", "circle_r0.5_T18", "tables/circle_r0.5_T18.npz"):
        assert pick(config.corrections, config.run, t18, spec)[:2] == (0.8, 1.05), spec
    assert pick(config.corrections, config.run, r1, "builtin:circle_r1.0_T18") == (0.95, 0.99, "run")


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"v_correction": 0.8}, "corrections[0]: names its tables either by table or by radius"),
        ({"table": "a", "radius_max_m": 1.0}, "corrections[0]: names its tables either"),
        ({"radius_min_m": 1.0, "radius_max_m": 0.5}, "corrections[0].radius_min_m"),
        ({"table": "a", "v_correction": 2.5}, "corrections[0].v_correction: must be in (0, 2]"),
        ({"table": "a", "omega_correction": 0.0}, "corrections[0].omega_correction"),
        ({"table": "a", "speed": 1.0}, "corrections[0].speed: unknown key"),
    ],
)
def test_bad_entries_name_the_key(entry: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):  # fmt: skip
        parse_config({"corrections": [entry]})


def test_a_table_switch_in_process_takes_its_own_correction() -> None:
    config = load_config(DEPLOY / "qbotd.toml")
    config = config.replace(pose_source="plant", drive_sink="plant")
    start = open_table("builtin:circle_r0.5_T9")
    plant = DiffDrivePlant(pose=Pose2D(0.5, 0.0, np.pi / 2))  # on the circle: error 0
    daemon = Daemon(config, start, PlantBase(plant), PlantPoseSource(plant),
                    table_name="builtin:circle_r0.5_T9")  # fmt: skip
    assert daemon.params.v_correction == 0.83
    for name, radius in (("circle_r1.25_T22", 1.25), ("circle_r0.2_T3.6", 0.2),
                         ("circle_r0.5_T18", 0.5)):  # fmt: skip
        table = open_table(f"builtin:{name}")
        assert daemon.apply_now(Request("load", table=table, table_name=name), 0.0) is None
        assert daemon.params.v_correction == TABLE3[radius], name
    # the law uses it: on the circle's start the command is the corrected nominal speed
    assert daemon.apply_now(Request("start", check_gate=False), 0.0) is None
    daemon.tick(0.0)
    plant.step(0.01)
    v_nominal = float(open_table("builtin:circle_r0.5_T18").nominal_at(0.0)[1][0])
    assert plant.state().v_mps == pytest.approx(0.83 * v_nominal, rel=1e-9)


def corrections_in(path: Path, table: str) -> float:
    """The v_correction a recorded run used: (u_v + K_v e) / u*_v per unsaturated tick."""
    cols: dict[str, list[np.ndarray]] = {}
    for chunk in rerun.chunk.RrdReader(path).stream():
        if "tick" in chunk.timeline_names:
            batch = chunk.to_record_batch()
            cols.setdefault(str(chunk.entity_path), []).append(
                np.asarray(batch.column("Scalars:scalars").flatten() if
                           "Scalars:scalars" in batch.schema.names else [])  # fmt: skip
            )
    get = {k: np.concatenate(v) for k, v in cols.items()}
    times = []
    for chunk in rerun.chunk.RrdReader(path).stream():
        if str(chunk.entity_path) == "/u/v" and "tick" in chunk.timeline_names:
            t = chunk.to_record_batch().column("trajectory_time").cast("int64")
            times.append(np.asarray(t) * 1e-9)
    t_s = np.concatenate(times)
    gains = open_table(table)
    u_nom = np.array([gains.nominal_at(float(t))[1][0] for t in t_s])
    k_e = sum(get[f"/gains/k_v_{a}"] * get[f"/error/e{a}"] for a in ("x", "y", "theta"))
    v = get["/u/v"]
    free = np.abs(v) + 0.5 * 0.235 * np.abs(get["/u/omega"]) < 0.65
    assert free.sum() > 20
    return float(np.median(((v + k_e) / u_nom)[free]))


@pytest.mark.system
def test_qbotctl_start_with_a_table_picks_its_correction(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    config = plant_config(tmp_path, port, max_duration_s=1.0)
    table3 = (DEPLOY / "qbotd.toml").read_text().split("\n[[corrections]]\n", 1)[1]
    table3 = "[[corrections]]\n" + table3.split("\n[online_calibration]", 1)[0]
    text = config.read_text() + "[start_gate]\nkind = \"none\"\n" + table3
    config.write_text(text)
    assert load_config(config).corrections == load_config(DEPLOY / "qbotd.toml").corrections
    robot = spawn("run", "--config", str(config), name="robot")
    qbotctl = [sys.executable, "-m", "qbotd.cli.qbotctl", "--connect", endpoint_of(port)]
    with client_when_up(port) as c:
        wait_status(c, lambda s: s.get("mode") == "idle", 30.0)
    assert robot.proc.poll() is None, robot.stderr()
    for n, (table, radius) in enumerate((("builtin:circle_r1.0_T18", 1.0),
                                         ("builtin:circle_r0.5_T9", 0.5))):  # fmt: skip
        done = subprocess.run([*qbotctl, "start", "--table", table], capture_output=True,
                              text=True, timeout=30, check=False)  # fmt: skip
        assert done.returncode == 0, done.stdout + done.stderr
        def recorded(count: int = n + 1, runs: Path = tmp_path / "runs") -> bool:
            files = list(runs.glob("*.rrd")) if runs.is_dir() else []
            return len(files) >= count and all(has_footer(p) for p in files)

        assert wait_until(recorded, 30.0, poll_s=0.1), "the 1 s run's recording never completed"
        path = sorted((tmp_path / "runs").glob("*.rrd"), key=lambda p: p.stat().st_mtime)[n]
        # 0.005: Table 3's values are 0.025 or more apart (see test_fragment_processes)
        assert corrections_in(path, table) == pytest.approx(TABLE3[radius], abs=0.005), table


def test_the_fallback_is_run_when_no_entry_matches() -> None:
    config = Config()
    t = open_table("builtin:circle_r0.5_T9")
    assert correction_for((), config.run, t, "builtin:circle_r0.5_T9") == (1.0, 1.0, "run")
