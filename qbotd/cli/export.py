"""``qbotd export RECORDING --to FILE.parquet|FILE.csv [--events FILE]``: a recorded run as a
table, one row per tick, columns named with their units (qbotd.analysis.export).

Exit status: 0 written, 2 a recording that cannot be read (missing, cut short, not a qbotd
recording, no ticks) or an output that cannot be written (unknown suffix, no such place).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "cmd_export"]

EPILOG = """\
example:
  qbotd sim --duration 9 --record run.rrd
  qbotd export run.rrd --to run.parquet --events events.csv
  python -c "import pyarrow.parquet as pq; print(pq.read_table('run.parquet').schema)"
"""


def cmd_export(args: argparse.Namespace) -> int:
    """Read the recording, write the ticks (and the events)."""
    from qbotd.analysis.export import ExportError, ReadError, check_output, tick_table, write_table
    from qbotd.recording.reader import read_tables

    try:
        check_output(args.to)
        if args.events is not None:
            check_output(args.events)
        rec = read_tables(args.recording)
        table = tick_table(rec)
        write_table(table, args.to)
        if args.events is not None:
            write_table(rec.events, args.events)
    except (ReadError, ExportError) as exc:
        print(f"qbotd export: {exc}", file=sys.stderr)
        return 2
    print(f"{args.to}: {table.num_rows} ticks x {table.num_columns} columns", file=sys.stderr)
    if args.events is not None:
        print(f"{args.events}: {rec.events.num_rows} events", file=sys.stderr)
    return 0


def add_parser(sub: Any) -> None:
    """Register ``qbotd export`` on the CLI's subparsers."""
    parser = sub.add_parser(
        "export",
        help="a recorded run as a Parquet or CSV table",
        description="Write every per-tick series of a qbotd recording as one row per tick: "
        "t_s (trajectory time) first, then tick, pose_x_m, pose_y_m, pose_theta_rad, "
        "nominal_*, error_*, u_v_mps, u_omega_radps, mode, k_11..k_23 (the LQR gain, "
        "row-major), pose_age_s, lateness_s, compute_s, and every other recorded series. "
        "The file's suffix picks the format: .parquet (pyarrow) or .csv.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("recording", type=Path, help="a .rrd recording written by qbotd")
    parser.add_argument("--to", type=Path, required=True, metavar="FILE",
                        help="FILE.parquet or FILE.csv: the ticks")  # fmt: skip
    parser.add_argument(
        "--events", type=Path, metavar="FILE",
        help="FILE.parquet or FILE.csv: the events (t_s, level, kind, detail)",
    )  # fmt: skip
    parser.set_defaults(func=cmd_export)
