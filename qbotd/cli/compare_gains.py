"""``qbotd compare-gains``: the same case tracked with the gain table and with its networks.

Runs :func:`qbotd.sim.inprocess.simulate` twice on one case (table, start pose, config, plant),
once with K(t) from the table's Hermite interpolation and once from its fitted networks
(``[gains] source = "network"``, :mod:`qbotd.control.table_load`), and prints the two run summaries
side by side, with the cost of one ``gains_at`` call of each measured in the same run.
Exit status: 0 when both runs finished, 1 when either did not, 2 on bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

from gains.nntable import NetworkGainTable, measure_tick_cost
from qbotd.cli.helpfmt import ExampleHelpFormatter
from qbotd.cli.sim import add_start_flags
from qbotd.config import Config, GainsSection, load_config
from qbotd.control.table_load import network_path, open_gains
from qbotd.control.table_source import BUILTIN_PREFIX
from qbotd.sim.inprocess import SimulationResult, simulate

__all__ = ["add_parser", "compare_gains"]

# What the side-by-side table shows, in this order: (key, label, scale, unit).
_ROWS = (
    ("settle_time_s", "settle time", 1.0, "s"),
    ("rms_position_error_m", "RMS error after settling", 1e3, "mm"),
    ("max_position_error_m", "max error", 1e3, "mm"),
    ("final_position_error_m", "final error", 1e3, "mm"),
    ("final_heading_error_rad", "final heading error", 1e3, "mrad"),
    ("path_length_m", "path length", 1.0, "m"),
)


def _side(result: SimulationResult) -> dict[str, Any]:
    summary = result.summary.to_dict() if result.summary else {}
    summary.pop("samples", None)
    final = summary.get("final_error") or [math.nan, math.nan, math.nan]
    return {
        **summary,
        "final_position_error_m": math.hypot(final[0], final[1]),
        "final_heading_error_rad": abs(final[2]),
        "mode": result.mode,
        "reason": result.reason,
    }


def compare_gains(
    table_spec: str,
    config: Config,
    *,
    network: str | None = None,
    x0: Any = None,
    dt_s: float = 0.01,
    check_gate: bool = True,
) -> dict[str, Any]:
    """Both runs' summaries, the network file used, and gains_at's cost for each."""
    table = open_gains(table_spec, dataclasses.replace(config, gains=GainsSection()), ".")
    if network is None:
        gains = dataclasses.replace(config.gains, source="network")
    else:  # a flag's path is taken from the working directory, as --table's
        path = network if network.startswith(BUILTIN_PREFIX) else str(Path(network).resolve())
        gains = GainsSection("network", path)
    networked = open_gains(table_spec, dataclasses.replace(config, gains=gains), ".")
    if not isinstance(networked, NetworkGainTable):  # pragma: no cover - source is "network"
        raise TypeError("the network source did not yield networks")
    runs = {
        name: _side(simulate(t, x0, dt_s=dt_s, config=config, check_gate=check_gate))
        for name, t in (("table", table), ("network", networked))
    }
    cost = measure_tick_cost(table, networked.network, calls=5_000)
    return {
        **runs,
        "table_file": table_spec,
        "network_file": str(network_path(table_spec, gains, config.base_dir, ".")),
        "gains_at_us": {"table": cost.table_us, "network": cost.network_us},
    }


def _print(report: dict[str, Any]) -> None:
    table, network = report["table"], report["network"]
    print(f"{'':<30}{'table':>12}{'network':>12}")
    for key, label, scale, unit in _ROWS:
        cells = []
        for side in (table, network):
            value = side.get(key)
            cells.append("never" if value is None else f"{scale * value:.4g}")
        print(f"{label + ' (' + unit + ')':<30}{cells[0]:>12}{cells[1]:>12}")
    print(f"{'mode':<30}{table['mode']:>12}{network['mode']:>12}")
    us = report["gains_at_us"]
    print(f"{'gains_at (us per call)':<30}{us['table']:>12.2f}{us['network']:>12.2f}")


def _cmd(args: argparse.Namespace) -> int:
    config = load_config(args.config) if args.config else Config()
    report = compare_gains(
        args.table,
        config,
        network=args.network,
        x0=args.x0,
        dt_s=args.dt,
        check_gate=not args.no_gate,
    )
    if args.json:
        print(json.dumps(report))
    else:
        _print(report)
    finished = all(report[side]["mode"] == "finished" for side in ("table", "network"))
    return 0 if finished else 1


def add_parser(sub: Any) -> None:
    """Register ``qbotd compare-gains`` on the CLI's subparsers."""
    parser = sub.add_parser(
        "compare-gains",
        help="the same case tracked with the gain table and with its fitted networks",
        description="Run the daemon's controller against the in-process plant (as qbotd "
        "simulate) twice on the same case: once with K(t) from the gain table, once from its "
        'fitted [1, 7, 7, 1] networks (the thesis\'s approach; [gains] source = "network"), '
        "x* and u* from the table both times. Print the tracking of each side by side: settle "
        "time, RMS error after settling, max and final error, path length, and the cost of "
        "one gains_at call of each, measured in the same run. Exit 0 if both runs finished, "
        "1 if not, 2 on bad input (a missing network, one fitted to another table).",
        epilog="examples: the shipped table against its shipped networks, then a table of\n"
        "your own against the networks fitted to it (found beside it by name):\n"
        "  qbotd compare-gains --table builtin:circle_r0.5_T9\n"
        "  python -m gains build --trajectory circle --radius 0.5 --period 9 \\\n"
        "      --duration 27 --dt 0.01 --out circle.npz\n"
        "  python -m gains fit-nn circle.npz --out circle.nn.npz\n"
        "  qbotd compare-gains --table circle.npz --x0=-0.5,0,-1.5708",
        formatter_class=ExampleHelpFormatter,
    )
    parser.add_argument("--table", required=True, help="gain table path or builtin:NAME")
    parser.add_argument(
        "--network",
        help="network file fitted to the table (default: the --config's [gains] network, "
        "else the table's sibling <table>.nn.npz; builtin:NAME for a shipped one)",
    )
    add_start_flags(parser)
    parser.add_argument("--no-gate", action="store_true", help="skip the safe-start-region check")
    parser.add_argument(
        "--config", type=Path, help="config for the controller, the limits and the plant"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=_cmd)
