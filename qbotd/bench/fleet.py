"""The fleet's benchmark: how many robots one machine runs with no fault and no overrun streak.

``python -m qbotd.bench.fleet [--robots 1,2,4,6,8,10,12] [--table T] [--duration S]
[--config FILE] [--json]`` runs ``qbotd sim --robots N`` (qbotd.sim.fleet_job: one world,
a router, N ``qbotd run`` daemons) for each N in turn, smallest first, and prints per N:
robots finished, faults, overruns (all robots), whether an overrun streak faulted a run,
the worst truth settle time, the minimum separation, the start spread, and the load
average before the run (the machine may be shared). It stops at the first N that does not
finish cleanly (``--keep-going`` runs the rest) and names the largest N that did.

The default table is the largest shipped circle (r = 1.25 m, T = 22 s): N robots in the
follow formation start 2 (0.8 r) sin(pi / N) apart, above the 0.4 m separation up to
N = 15, so the count is limited by the machine, not by the geometry.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

from qbotd.sim.fleet_config import FleetRunParams
from qbotd.sim.fleet_job import FleetOptions, run_fleet

__all__ = ["bench_fleet", "main"]

TABLE = "builtin:circle_r1.25_T22"
OVERRUN = "overran"  # in the fault reason of an overrun streak (qbotd.runtime.daemon)


def _row(n: int, result: dict[str, Any], load: float, wall_s: float) -> dict[str, Any]:
    fleet = result["fleet"]
    streak = any(OVERRUN in str(f.get("reason", "")) for f in fleet["faults"])
    return {
        "robots": n,
        "finished": fleet["finished"],
        "faults": len(fleet["faults"]),
        "fault_reasons": sorted({str(f["reason"]) for f in fleet["faults"]}),
        "overruns": fleet["overruns"],
        "overrun_streak": streak,
        "worst_settle_time_s": fleet["worst_settle_time_s"],
        "min_separation_m": fleet["min_separation_m"],
        "start_spread_s": fleet["start_spread_s"],
        "load_1min": load,
        "wall_s": wall_s,
        "ok": fleet["finished"] == n and not fleet["faults"] and not streak,
    }


def bench_fleet(
    counts: list[int], *, table: str = TABLE, duration_s: float = 15.0,
    base: dict[str, Any] | None = None, keep_going: bool = False,
) -> dict[str, Any]:  # fmt: skip
    """Run each fleet size; ``{"rows": [...], "largest_clean": N or None}``."""
    rows: list[dict[str, Any]] = []
    for n in sorted(counts):
        load = os.getloadavg()[0]
        t0 = time.monotonic()
        result = run_fleet(FleetOptions(
            robots=n, table=table, run=FleetRunParams(duration_s=duration_s), base_config=base,
            ready_timeout_s=30.0 + 10.0 * n,
        ))  # fmt: skip
        row = _row(n, result, load, time.monotonic() - t0)
        rows.append(row)
        print(_line(row), file=sys.stderr, flush=True)
        if not row["ok"] and not keep_going:
            break
    clean = [r["robots"] for r in rows if r["ok"]]
    return {"rows": rows, "largest_clean": max(clean) if clean else None,
            "table": table, "duration_s": duration_s, "cpus": os.cpu_count()}  # fmt: skip


def _fmt(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def _line(r: dict[str, Any]) -> str:
    return (
        f"N={r['robots']:<3d} finished={r['finished']:<3d} faults={r['faults']:<3d} "
        f"overruns={r['overruns']:<5d} streak={'yes' if r['overrun_streak'] else 'no ':<3s} "
        f"settle={_fmt(r['worst_settle_time_s'], '.2f')} s "
        f"separation={_fmt(r['min_separation_m'], '.3f')} m "
        f"spread={_fmt(r['start_spread_s'] and 1000 * r['start_spread_s'], '.1f')} ms "
        f"load={r['load_1min']:.1f} wall={r['wall_s']:.0f} s"
        + (f"  ({'; '.join(r['fault_reasons'])})" if r["fault_reasons"] else "")
    )


def main(argv: list[str] | None = None) -> int:
    """Print the table (or, with --json, one JSON object)."""
    p = argparse.ArgumentParser(prog="python -m qbotd.bench.fleet", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument("--robots", default="1,2,4,6,8,10,12", help="fleet sizes, comma-separated")
    p.add_argument("--table", default=TABLE, help=f"gain table (default {TABLE})")
    p.add_argument("--duration", type=float, default=15.0, help="trajectory time per run, s")
    p.add_argument("--config", type=Path, help="base config of every daemon (qbotd sim --config)")
    p.add_argument("--keep-going", action="store_true", help="run every size, failed or not")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    counts = [int(w) for w in args.robots.split(",") if w.strip()]
    base = tomllib.loads(args.config.read_text()) if args.config else None
    out = bench_fleet(counts, table=args.table, duration_s=args.duration, base=base,
                      keep_going=args.keep_going)  # fmt: skip
    if args.json:
        print(json.dumps(out))
    else:
        for row in out["rows"]:
            print(_line(row))
        print(f"largest N with no fault and no overrun streak: {out['largest_clean']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
