"""``python -m gains fit-nn`` and ``python -m gains compare``: the network approximator's CLI.

:func:`register` adds both subcommands to the main ``gains`` parser; ``python -m
gains.cli_nn`` runs them standalone. Bad input (unreadable table or network file, bad
numbers, an output path that is a directory or the input itself) exits 2 with one line
on stderr and writes nothing. Progress goes to stderr, results to stdout.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gains.argtypes import fraction, int_at_least
from gains.compare import TABLE_GOAL, Comparison, compare
from gains.errors import GainsError
from gains.nn import ACCEPT_FRACTION, ENTRY_NAMES, load_network, save_network
from gains.nnoptions import AUTO_SAMPLES, METHODS, FitOptions, FitProgress, ProgressCallback
from gains.nnpool import default_jobs, fit_networks_parallel
from gains.tablefile import load_table

__all__ = ["main", "register"]


def _fail(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return 2


def _command_line(args: argparse.Namespace) -> str:
    argv = getattr(args, "argv", None)
    if argv is None:
        argv = sys.argv[1:]
    return shlex.join(["python", "-m", "gains", *argv])


def _progress_printer(options: FitOptions, jobs: int) -> ProgressCallback:
    """Prints what the fit is about to do, then each restart's line (an entry's all at once,
    when that entry is done), the done ones counting the entries, on stderr."""
    print(
        f"fit-nn: fitting 6 entries in {jobs} worker process{'es' if jobs > 1 else ''}, "
        f"each up to {options.max_restarts} restarts of {options.epochs} epochs",
        file=sys.stderr,
        flush=True,
    )
    finished = 0

    def show(p: FitProgress) -> None:
        nonlocal finished
        finished += p.done
        verdict = f"done ({finished} of 6 entries)" if p.done else "restarting"
        print(
            f"fit-nn: {p.entry} restart {p.restart}: max error {100 * p.max_fraction:.4f} % of "
            f"range (best {100 * p.best_max_fraction:.4f} %), {p.epochs} epochs, "
            f"{p.elapsed_s:.1f} s, {verdict}",
            file=sys.stderr,
            flush=True,
        )

    return show


def cmd_fit_nn(args: argparse.Namespace) -> int:
    """Fit the six networks to TABLE and write them to --out."""
    out: Path = args.out
    if out.is_dir():
        return _fail(f"--out {out} is a directory")
    if out.exists() and out.resolve() == Path(args.table).resolve():
        return _fail("--out must not be the input table")
    try:
        options = FitOptions(
            seed=args.seed,
            epochs=args.epochs,
            max_restarts=args.restarts,
            target_fraction=args.target,
            stride=args.stride,
            method=args.method,
        )
        table = load_table(args.table)
    except GainsError as exc:
        return _fail(str(exc))
    start = time.perf_counter()
    network = fit_networks_parallel(
        table,
        options,
        progress=None if args.quiet else _progress_printer(options, min(6, args.jobs)),
        jobs=args.jobs,
        command=_command_line(args),
    )
    elapsed_s = time.perf_counter() - start
    save_network(network, out)
    entries = network.meta["training"]["entries"]
    worst = max(e["max_error_fraction_of_range"] for e in entries)
    summary = {
        "out": str(out),
        "training_s": round(elapsed_s, 2),
        "seed": options.seed,
        "max_error_fraction_of_range": {
            e["entry"]: e["max_error_fraction_of_range"] for e in entries
        },
        "restarts": {e["entry"]: e["restarts"] for e in entries},
        "jobs": network.meta["training"]["jobs"],
        "stride": network.meta["training"]["stride"],
        "goal_fraction_of_range": ACCEPT_FRACTION,
        "ok": worst <= ACCEPT_FRACTION,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        training = network.meta["training"]
        print(
            f"wrote {out}: six [1, 7, 7, 1] networks in {elapsed_s:.1f} s (seed {options.seed}, "
            f"{training['samples']} samples, {training['jobs']} worker(s))"
        )
        for e in entries:
            print(
                f"  {e['entry']}: max error {100 * e['max_error_fraction_of_range']:.4f} % of "
                f"range at the table's interval midpoints, {e['restarts']} restart(s)"
            )
        verdict = "OK" if summary["ok"] else "MISSED"
        print(
            f"worst {100 * worst:.4f} % of range (goal <= {100 * ACCEPT_FRACTION:g} %): {verdict}"
        )
    return 0 if summary["ok"] else 1


def _print_comparison(c: Comparison) -> None:
    print(
        f"{c.samples} off-grid times (seed {c.seed}) against a dense DOP853 solve at "
        "rtol 1e-13, atol 1e-15"
    )
    header = f"{'entry':<6}{'range':>10}{'table max':>12}{'table rms':>12}"
    if c.network is not None:
        header += f"{'net max':>12}{'net rms':>12}{'net max/range':>15}"
    print(header)
    for i, name in enumerate(ENTRY_NAMES):
        r, col = divmod(i, 3)
        row = (
            f"{name:<6}{c.range[r, col]:>10.4f}{c.table.max_abs[r, col]:>12.2e}"
            f"{c.table.rms[r, col]:>12.2e}"
        )
        if c.network is not None:
            frac = c.network.max_abs[r, col] / c.scale[r, col]
            row += (
                f"{c.network.max_abs[r, col]:>12.2e}{c.network.rms[r, col]:>12.2e}"
                f"{100 * frac:>13.4f} %"
            )
        print(row)
    print(
        f"table: gain_at {c.table.us_per_call:.2f} us per call; max error "
        f"{c.table.max_abs.max():.2e} (goal <= {TABLE_GOAL:g}): "
        f"{'OK' if c.table_ok else 'MISSED'}"
    )
    if c.network is not None:
        worst = float(np.max(c.network.max_abs / c.scale))
        print(
            f"networks: gain_at {c.network.us_per_call:.2f} us per call; worst max error "
            f"{100 * worst:.4f} % of range (goal <= {100 * ACCEPT_FRACTION:g} %): "
            f"{'OK' if c.network_ok else 'MISSED'}"
        )


def cmd_compare(args: argparse.Namespace) -> int:
    """Compare TABLE (and --nn networks) with a tighter solve; exit 1 if a goal is missed."""
    try:
        table = load_table(args.table)
        network = None if args.nn is None else load_network(args.nn)
        if network is not None:
            network.check_matches(table)
    except GainsError as exc:
        return _fail(str(exc))
    result = compare(table, network, samples=args.samples, seed=args.seed)
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        _print_comparison(result)
    return 0 if result.table_ok and result.network_ok is not False else 1


def register(subparsers: Any) -> None:
    """Add the ``fit-nn`` and ``compare`` subcommands to the ``gains`` parser."""
    fit = subparsers.add_parser(
        "fit-nn",
        help="fit the six [1, 7, 7, 1] gain networks to a table (Levenberg-Marquardt)",
        description="Fit one [1, 7, 7, 1] tanh network per gain entry to TABLE by "
        "Levenberg-Marquardt with the analytic Jacobian (as MATLAB's trainlm), restarting "
        "(seeded) until the max "
        "error at the table's interval midpoints is within --target of the entry's range. "
        "The six entries are fitted in --jobs worker processes with a one-thread BLAS each. "
        "Progress goes to stderr (an entry's restarts when that entry is done). "
        "Exit 0 if every entry is within 1 % of its range, 1 if not "
        "(the file is written either way), 2 on bad input (nothing written).",
    )
    fit.add_argument("table", type=Path, help="gain-table file (from `python -m gains build`)")
    fit.add_argument("--out", type=Path, required=True, help="network file to write (.npz)")
    fit.add_argument("--seed", type=int_at_least(0), default=0, help="master seed (default 0)")
    fit.add_argument(
        "--epochs",
        type=int_at_least(1),
        default=2000,
        help="Levenberg-Marquardt iterations per restart (default 2000)",
    )
    fit.add_argument(
        "--method",
        choices=METHODS,
        default="trainlm",
        help="trainlm: MATLAB trainlm's LM iteration in numpy, reproducible (default); "
        "minpack: scipy least_squares(method='lm'), not reproducible within a process",
    )
    fit.add_argument(
        "--restarts", type=int_at_least(1), default=8, help="most restarts per entry (default 8)"
    )
    fit.add_argument(
        "--target",
        type=fraction,
        default=0.005,
        help="stop restarting at this max error, as a fraction of the range (default 0.005, "
        "half the 1 %% goal)",
    )
    fit.add_argument(
        "--stride",
        type=int_at_least(0),
        default=0,
        help=f"train on every Nth grid sample (default 0: the N leaving about {AUTO_SAMPLES}); "
        "the check is always at every interval midpoint",
    )
    fit.add_argument(
        "--jobs",
        type=int_at_least(1),
        default=default_jobs(),
        help=f"worker processes, one entry each at a time (default {default_jobs()}: the cores)",
    )
    fit.add_argument("--quiet", action="store_true", help="no progress on stderr")
    fit.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    fit.set_defaults(func=cmd_fit_nn, parser=fit)

    cmp = subparsers.add_parser(
        "compare",
        help="table (and network) errors against a tighter Riccati solve, and time per call",
        description="Evaluate TABLE's interpolation (and the --nn networks) at seeded random "
        "off-grid times against an independent dense solve at rtol 1e-13, and print max and "
        "RMS error per gain entry and the evaluation time per gain_at call. Exit 0 if the "
        "table is within 1e-6 and the networks within 1 % of each entry's range, 1 if not, "
        "2 on bad input.",
    )
    cmp.add_argument("table", type=Path, help="gain-table file")
    cmp.add_argument("--nn", type=Path, help="network file fitted to TABLE (from fit-nn)")
    cmp.add_argument(
        "--samples", type=int_at_least(1), default=10_000, help="off-grid times (default 10000)"
    )
    cmp.add_argument("--seed", type=int_at_least(0), default=0, help="seed of the times")
    cmp.add_argument("--json", action="store_true", help="print one JSON object")
    cmp.set_defaults(func=cmd_compare, parser=cmp)


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point (``python -m gains.cli_nn``); returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m gains.cli_nn", description=__doc__)
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    status: int = args.func(args)
    return status


if __name__ == "__main__":
    sys.exit(main())
