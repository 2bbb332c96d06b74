"""Drivers by URL: one registry of schemes, built-in and from the ``qbotd.drivers`` entry points.

In the spirit of pyserial's ``serial_for_url``: ``open_base("kobuki:///dev/kobuki", options)``
and ``open_pose_source("natnet://192.168.1.10?body=1", options, base=base)``. A scheme is a
:class:`DriverSpec`: its name, its factories (a base, a pose source, or both) and the
config section its options come from. The built-in schemes (``kobuki``, ``natnet``,
``odometry``, ``plant``) are in ``drivers.builtin``; a package outside this repository adds
one by declaring an entry point in the group ``qbotd.drivers`` that names a DriverSpec, or
a callable returning one (or a list of them)::

    [project.entry-points."qbotd.drivers"]
    unicycle = "unicycle_driver:driver"

Options are a table (the config section, names to plain values); what the URL says wins
over the table. Every error is a DriverOptionError (a bad URL or option, naming the key)
or another DriverError (a device that does not answer).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from enum import StrEnum
from importlib import metadata
from typing import Any, Final

from drivers.driver_url import DriverUrl
from drivers.hal import Base, PoseSource
from drivers.options import DriverOptionError

__all__ = [
    "ENTRY_POINT_GROUP",
    "OLD_DRIVER_NAMES",
    "DriverContext",
    "DriverKind",
    "DriverSpec",
    "Registry",
    "check_drivers",
    "default_registry",
    "open_base",
    "open_pose_source",
    "preflight",
]

logger = logging.getLogger(__name__)

ENTRY_POINT_GROUP: Final = "qbotd.drivers"

# The old driver names (config keys pose_source and drive_sink) and the URLs they mean;
# the options come from the same sections as before ([kobuki] port, [natnet] server ...).
OLD_DRIVER_NAMES: Final = {
    "kobuki": "kobuki:",
    "natnet": "natnet:",
    "odometry": "odometry:",
    "plant": "plant:",
}


class DriverKind(StrEnum):
    """What a scheme provides."""

    BASE = "base"
    POSE = "pose"


@dataclass(frozen=True)
class DriverContext:
    """What the daemon tells every driver it opens.

    silence_limit_s: the one silence limit (``[safety] feedback_timeout_s``): a base with a
    link goes offline after this long without feedback. wheel_base_m: the robot's axle
    (a simulated base uses it). pose_fresh_s: how old a pose may be and still count as
    fresh. clock: the monotonic clock.
    """

    silence_limit_s: float = 0.2
    wheel_base_m: float = 0.235
    pose_fresh_s: float = 0.05
    clock: Callable[[], float] = time.monotonic


BaseFactory = Callable[[DriverUrl, Mapping[str, Any], DriverContext], Base]
PoseFactory = Callable[[DriverUrl, Mapping[str, Any], DriverContext, Base], PoseSource]
Checker = Callable[[DriverUrl, Mapping[str, Any]], None]


@dataclass(frozen=True)
class DriverSpec:
    """A scheme.

    open_base, open_pose: the factories (None: the scheme is not that kind); a pose
    factory gets the opened base (an odometry or simulated pose needs it). check: validates
    the URL and options without opening anything (config load time). preflight: checks
    what depends on this machine (a name resolves), run before any driver of the
    deployment opens, so a typo fails at once and not after the base's wait. section: the config
    section of its options ("" for none). paired: base and pose source only together (the
    in-process plant, whose pose is its own base's). stops_alone: ``qbotd stop-base`` can
    stop the base without the daemon (False for an in-process base, which nothing
    outlives). about: one line for listings.
    """

    scheme: str
    open_base: BaseFactory | None = None
    open_pose: PoseFactory | None = None
    check: Checker | None = None
    preflight: Checker | None = None
    section: str = ""
    paired: bool = False
    stops_alone: bool = True
    about: str = ""

    @property
    def kinds(self) -> frozenset[DriverKind]:
        """What the scheme provides."""
        factories = ((DriverKind.BASE, self.open_base), (DriverKind.POSE, self.open_pose))
        return frozenset(kind for kind, factory in factories if factory is not None)


class Registry:
    """Schemes by name. The entry points are read once, on the first lookup; a built-in
    scheme wins over an entry point of the same name. Thread-safe."""

    def __init__(self, specs: Iterable[DriverSpec] = (), *, entry_points: bool = True) -> None:
        self._specs = {spec.scheme: spec for spec in specs}
        self._entry_points = entry_points
        self._failures: list[str] = []
        self._lock = threading.Lock()

    def register(self, spec: DriverSpec) -> None:
        """Add (or replace) a scheme."""
        with self._lock:
            self._specs[spec.scheme] = spec

    def schemes(self) -> tuple[str, ...]:
        """The known schemes, sorted."""
        self._load_entry_points()
        return tuple(sorted(self._specs))

    def spec(self, scheme: str, key: str = "url") -> DriverSpec:
        """The scheme's spec; DriverOptionError listing the known ones if there is none."""
        self._load_entry_points()
        spec = self._specs.get(scheme)
        if spec is None:
            failed = f"; entry points that failed to load: {'; '.join(self._failures)}"
            raise DriverOptionError(
                f"{key}: unknown driver scheme {scheme!r} (known: {', '.join(self.schemes())}"
                f"{failed if self._failures else ''})"
            )
        return spec

    def spec_for(self, url: DriverUrl, kind: DriverKind) -> DriverSpec:
        """The spec of ``url``'s scheme, which must provide ``kind``."""
        spec = self.spec(url.scheme, url.key)
        if kind not in spec.kinds:
            what = " and ".join(sorted(spec.kinds)) or "nothing"
            raise url.error(f"{spec.scheme}: is not a {kind} driver (it provides {what})")
        return spec

    def open_base(
        self, url: DriverUrl | str, options: Mapping[str, Any] | None = None,
        context: DriverContext | None = None,
    ) -> Base:  # fmt: skip
        """Open the base ``url`` names."""
        url = _url(url, "base")
        factory = self.spec_for(url, DriverKind.BASE).open_base
        assert factory is not None
        return factory(url, options or {}, context or DriverContext())

    def open_pose_source(
        self, url: DriverUrl | str, options: Mapping[str, Any] | None = None,
        context: DriverContext | None = None, *, base: Base,
    ) -> PoseSource:  # fmt: skip
        """Open the pose source ``url`` names, for the opened ``base``."""
        url = _url(url, "pose")
        factory = self.spec_for(url, DriverKind.POSE).open_pose
        assert factory is not None
        return factory(url, options or {}, context or DriverContext(), base)

    def _load_entry_points(self) -> None:
        with self._lock:
            if not self._entry_points:
                return
            self._entry_points = False
            for point in metadata.entry_points(group=ENTRY_POINT_GROUP):
                try:
                    specs = _specs_of(point.load())
                except Exception as exc:  # a broken plugin must not take the built-ins down
                    logger.warning("driver entry point %s failed to load: %s", point.value, exc)
                    self._failures.append(f"{point.name} ({point.value}): {exc}")
                    continue
                for spec in specs:
                    if spec.scheme in self._specs:
                        logger.warning("entry point %s: scheme %r already known, ignored",
                                       point.value, spec.scheme)  # fmt: skip
                    else:
                        self._specs[spec.scheme] = spec


def _specs_of(obj: object) -> list[DriverSpec]:
    if isinstance(obj, DriverSpec):
        return [obj]
    if callable(obj):
        obj = obj()
    if isinstance(obj, DriverSpec):
        return [obj]
    if isinstance(obj, Iterable) and all(isinstance(s, DriverSpec) for s in obj):
        return list(obj)
    raise TypeError(f"gives {obj!r}, not a DriverSpec")


def _url(url: DriverUrl | str, kind: str) -> DriverUrl:
    return url if isinstance(url, DriverUrl) else DriverUrl.parse(url, kind)


_DEFAULT: Registry | None = None
_DEFAULT_LOCK = threading.Lock()


def default_registry() -> Registry:
    """The process's registry: the built-in schemes and the entry points."""
    global _DEFAULT
    with _DEFAULT_LOCK:
        if _DEFAULT is None:
            from drivers.builtin import BUILTIN_DRIVERS

            _DEFAULT = Registry(BUILTIN_DRIVERS)
        return _DEFAULT


def open_base(
    url: DriverUrl | str, options: Mapping[str, Any] | None = None,
    context: DriverContext | None = None,
) -> Base:  # fmt: skip
    """Open the base ``url`` names (the default registry)."""
    return default_registry().open_base(url, options, context)


def open_pose_source(
    url: DriverUrl | str, options: Mapping[str, Any] | None = None,
    context: DriverContext | None = None, *, base: Base,
) -> PoseSource:  # fmt: skip
    """Open the pose source ``url`` names for ``base`` (the default registry)."""
    return default_registry().open_pose_source(url, options, context, base=base)


def preflight(
    urls: Iterable[DriverUrl], options: Callable[[DriverSpec], Mapping[str, Any]],
    registry: Registry | None = None,
) -> None:  # fmt: skip
    """Run the preflight checks of the drivers ``urls`` name (before opening any)."""
    registry = registry or default_registry()
    for url in urls:
        spec = registry.spec(url.scheme, url.key)
        if spec.preflight is not None:
            spec.preflight(url, options(spec))


def check_drivers(
    base: DriverUrl, pose: DriverUrl, options: Callable[[DriverSpec], Mapping[str, Any]],
    registry: Registry | None = None,
) -> None:  # fmt: skip
    """Check a base and a pose source URL without opening anything: known schemes of the
    right kinds that go together, and the URLs and options each driver's check accepts.
    ``options(spec)`` gives the table of a scheme's section."""
    registry = registry or default_registry()
    base_spec = registry.spec_for(base, DriverKind.BASE)
    pose_spec = registry.spec_for(pose, DriverKind.POSE)
    for spec in (base_spec, pose_spec):
        if spec.paired and base.scheme != pose.scheme:
            raise pose.error(
                f"{spec.scheme}: is base and pose source together: give {base.key} and "
                f"{pose.key} both as \"{spec.scheme}:\" "
                f"(they are {base.scheme}: and {pose.scheme}:)"
            )
    for url, spec in ((base, base_spec), (pose, pose_spec)):
        if spec.check is not None:
            spec.check(url, options(spec))
