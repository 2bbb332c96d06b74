"""Zenoh commands to daemon requests: tables are loaded here, off the loop thread."""

from __future__ import annotations

from gains import GainsError, GainTable
from qbotd.config import Config
from qbotd.daemon import Daemon, Request
from qbotd.tables import open_table
from qbotd.telemetry import Command, CommandReply, LoadCommand, StartCommand, StopCommand

__all__ = ["CommandBridge"]


class CommandBridge:
    """Implements the telemetry CommandHandler for a Daemon.

    A table named in ``start`` or ``load`` is read and validated on the calling (zenoh)
    thread; the loop thread only swaps the loaded table in.
    """

    def __init__(self, daemon: Daemon, config: Config) -> None:
        self._daemon = daemon
        self._config = config

    def handle(self, command: Command) -> CommandReply:
        """Apply one validated command; refusals carry the reason."""
        daemon = self._daemon
        match command:
            case StopCommand():
                error = daemon.submit(Request("stop"))
            case LoadCommand(table=spec):
                try:
                    table = open_table(spec, self._config.base_dir)
                except GainsError as exc:
                    return CommandReply.refused(str(exc), mode=daemon.mode.value)
                error = daemon.submit(Request("load", table=table, table_name=spec))
            case StartCommand(table=spec, x0=x0, check_x0=check):
                new_table: GainTable | None = None
                if spec is not None:
                    try:
                        new_table = open_table(spec, self._config.base_dir)
                    except GainsError as exc:
                        return CommandReply.refused(str(exc), mode=daemon.mode.value)
                error = daemon.submit(
                    Request(
                        "start", table=new_table, table_name=spec, check_gate=check, expected_x0=x0
                    )
                )
        if error is not None:
            return CommandReply.refused(error, mode=daemon.mode.value)
        return CommandReply(ok=True, mode=daemon.mode.value)
