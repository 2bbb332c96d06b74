"""``qbotd``: run the service, the simulated main job, batch simulations, and stop the base.

    qbotd run --config PATH         the service (what systemd starts)
    qbotd sim [...]                 the thesis's default case against the world simulator
    qbotd simulate --table --x0     the controller against the in-process plant, fast
    qbotd stop-base --config PATH   command the base to stop (systemd's ExecStopPost)

Exit status: 0 success, 1 a run or start-up failed, 2 bad arguments or configuration.
"""

from __future__ import annotations

import argparse
import inspect
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from drivers import cliargs
from gains import GainsError
from qbotd.bench import report as benchreport
from qbotd.cli import basin as cli_basin
from qbotd.cli import calibrate as cli_calibrate
from qbotd.cli import compare as cli_compare
from qbotd.cli import compare_gains as cli_gains
from qbotd.cli import export as cli_export
from qbotd.cli import router as cli_router
from qbotd.cli import sim as cli_sim
from qbotd.config import ConfigError, load_config
from qbotd.control import table_load as tableload
from qbotd.runtime.driver_factory import StartupError

__all__ = ["main"]

logger = logging.getLogger("qbotd")


def cmd_run(args: argparse.Namespace) -> int:
    """The service, until SIGTERM or SIGINT."""
    from qbotd.runtime.service import Service

    config = load_config(args.config)
    table = tableload.open_gains(config.run.table, config)
    result = Service(config, table, table_name=config.run.table).run()
    logger.info("stopped in mode %s (%s)", result.mode, result.reason)
    return 0


def cmd_stop_base(args: argparse.Namespace) -> int:
    """Stop the configured base without the daemon (through its driver, [drivers] base).

    Exit status: 0 stopped, or nothing to stop (an in-process plant); 1 the base could not
    be opened or stopped; 2 a bad config; 3 the base's driver cannot stop it without the
    daemon."""
    from qbotd.cli.stop_base import stop_base

    config = load_config(args.config)
    return stop_base(config)


def make_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(
        prog="qbotd",
        description="Time-varying LQR trajectory tracking for the Quanser QBot 2 (Kobuki base) "
        "with OptiTrack pose.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser(
        "run", help="run the service (what systemd starts)", description=cmd_run.__doc__
    )
    run.add_argument(
        "--config", type=Path, required=True, help="TOML config (see deploy/qbotd.toml)"
    )
    run.set_defaults(func=cmd_run)

    cli_sim.add_parsers(sub)

    stop = sub.add_parser(
        "stop-base",
        help="command the base to stop (ExecStopPost)",
        description=inspect.cleandoc(cmd_stop_base.__doc__ or ""),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    stop.add_argument("--config", type=Path, required=True, help="the service's TOML config")
    stop.set_defaults(func=cmd_stop_base)
    benchreport.add_parser(sub)
    cli_gains.add_parser(sub)
    cli_calibrate.add_parser(sub)
    cli_export.add_parser(sub)
    cli_compare.add_parser(sub)
    cli_basin.add_parser(sub)
    cli_router.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qbotd`` console script."""
    parser = make_parser()
    args = parser.parse_args(cliargs.pose_argv(argv))
    logging.basicConfig(
        level=logging.DEBUG
        if args.verbose
        else logging.WARNING
        if getattr(args, "json", False)
        else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        status: int = args.func(args)
    except (ConfigError, GainsError) as exc:
        print(f"qbotd {args.command}: {exc}", file=sys.stderr)
        return 2
    except StartupError as exc:
        print(f"qbotd {args.command}: cannot start: {exc}", file=sys.stderr)
        return 1
    return status
