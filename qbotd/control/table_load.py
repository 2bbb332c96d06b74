"""Loading a gain table for a command: never from anything but a regular file, never unbounded.

A table named in a ``load`` or ``start`` command is a path an operator typed; it may be a
FIFO, a device or a file on a stuck network mount. The path is checked with ``stat`` first
(only regular files are opened), and the load runs on its own daemon thread that the caller
waits for with a deadline: a load that hangs anyway costs one parked thread, never the
command channel, and no new load starts while one is still parked.

With ``[gains] source = "network"`` every load (at start-up: :func:`open_gains`; on a
switch: :class:`TableLoader`) also opens the table's network file, checked the same way,
and returns the table with K(t) from its networks (:class:`gains.nntable.NetworkGainTable`).
A missing network, one fitted to another table, or a file that is not a network is refused
in one line naming ``gains.network`` (a ConfigError at start-up; a refused command on a
switch, which keeps the running table).
"""

from __future__ import annotations

import logging
import os
import stat
import threading
from pathlib import Path

from gains import GainsError, GainTable
from gains.nn import NetworkError, load_network
from gains.nntable import NetworkGainTable
from qbotd.config import Config, ConfigError
from qbotd.config.gains import GainsSection
from qbotd.control.table_source import BUILTIN_PREFIX, open_table, resolve_table

__all__ = ["TableLoadError", "TableLoader", "network_path", "open_gains", "with_gains_source"]

NETWORK_SUFFIX = ".nn.npz"

logger = logging.getLogger(__name__)


class TableLoadError(ValueError):
    """The table cannot be loaded; the message says why, in one line."""


def _check_regular(path: Path, what: str) -> None:
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise TableLoadError(f"cannot read {what} {path}: {exc.strerror}") from None
    if not stat.S_ISREG(mode):
        kind = (
            "a FIFO"
            if stat.S_ISFIFO(mode)
            else "a directory"
            if stat.S_ISDIR(mode)
            else ("a device or socket")
        )
        raise TableLoadError(f"{what} {path} is {kind}, not a regular file; not opened")


def check_regular_file(spec: str, base_dir: Path) -> None:
    """Raise TableLoadError unless ``spec`` names an existing regular file."""
    if spec.startswith(BUILTIN_PREFIX):
        return
    _check_regular(resolve_table(spec, base_dir), "the table")


def network_path(
    table_spec: str, gains: GainsSection, base_dir: Path | str, table_base_dir: Path | str
) -> Path:
    """The network file for the table ``table_spec``: ``gains.network`` (relative to
    ``base_dir``; builtin:NAME for a shipped one) or, if empty, the table's sibling."""
    spec = gains.network
    if spec and not spec.startswith(BUILTIN_PREFIX):
        return resolve_table(spec, base_dir)
    # builtin:NAME names gains/tables/NAME.nn.npz; no name: the table's own sibling.
    table = resolve_table(spec or table_spec, base_dir if spec else table_base_dir)
    return table.with_name(table.name.removesuffix(".npz") + NETWORK_SUFFIX)


def with_gains_source(
    table: GainTable,
    table_spec: str,
    gains: GainsSection,
    base_dir: Path | str,
    table_base_dir: Path | str | None = None,
) -> GainTable:
    """``table`` itself for source = "table"; with K from its networks for "network".

    Raises ConfigError naming ``gains.network`` (missing, not a regular file, not a
    network file, or fitted to another table): a user's error, reported in one line."""
    if gains.source != "network":
        return table
    path = network_path(table_spec, gains, base_dir, table_base_dir or base_dir)
    key = "gains.network" + ("" if gains.network else f" (default: the sibling of {table_spec})")
    if not path.exists():
        raise ConfigError(
            f"{key}: no network file {path}; fit one with "
            f"`python -m gains fit-nn TABLE --out {path}` or set [gains] network"
        )
    try:
        _check_regular(path, "the network file")
        network = load_network(path)
    except (TableLoadError, NetworkError) as exc:
        raise ConfigError(f"{key}: {exc}") from None
    try:
        networked = NetworkGainTable(table, network)
    except NetworkError:
        raise ConfigError(
            f"{key}: {path} was fitted to another table than {table_spec} (reference, weights, "
            "horizon or dt differ); refit it with `python -m gains fit-nn`"
        ) from None
    logger.info("gains: K(t) of %s from its networks in %s", table_spec, path)
    return networked


def open_gains(spec: str, config: Config, table_base_dir: Path | str | None = None) -> GainTable:
    """The table ``spec`` names (relative to ``table_base_dir``, default the config's
    directory), with K(t) as ``config.gains`` says. Raises GainsError or ConfigError."""
    base = table_base_dir if table_base_dir is not None else config.base_dir
    table = open_table(spec, base)
    return with_gains_source(table, spec, config.gains, config.base_dir, base)


class TableLoader:
    """Loads tables on a worker thread with a bounded wait (one load at a time).

    Owner: ``_busy`` is guarded by ``_lock``; a worker clears it when its load ends, even
    one whose caller stopped waiting. ``gains``: the [gains] section every load honours.
    """

    def __init__(self, base_dir: Path, gains: GainsSection | None = None) -> None:
        self._base_dir = base_dir
        self._gains = gains or GainsSection()
        self._lock = threading.Lock()
        self._busy: str | None = None

    def load(self, spec: str, timeout_s: float) -> GainTable:
        """The table ``spec`` names, loaded within ``timeout_s``; raises TableLoadError."""
        check_regular_file(spec, self._base_dir)
        with self._lock:
            if self._busy is not None:
                raise TableLoadError(f"the load of {self._busy} has not ended yet; try later")
            self._busy = spec
        result: list[GainTable | BaseException] = []

        def work() -> None:
            try:
                table = open_table(spec, self._base_dir)
                result.append(with_gains_source(table, spec, self._gains, self._base_dir))
            except (GainsError, OSError, ValueError) as exc:
                result.append(exc)
            finally:
                with self._lock:
                    self._busy = None

        worker = threading.Thread(target=work, name="qbotd-table-load", daemon=True)
        worker.start()
        worker.join(max(timeout_s, 0.0))
        if not result:
            raise TableLoadError(f"loading the table {spec} took over {timeout_s:g} s; not applied")
        value = result[0]
        if isinstance(value, BaseException):
            raise TableLoadError(str(value)) from None
        return value
