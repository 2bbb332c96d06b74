"""Turn a NatNet client's counters into sentences that name the likely causes of silence."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from drivers.natnet.models import ModelDefinitions
from drivers.natnet.samples import ClientStats

__all__ = ["FIRST_LOG_S", "ClientSetup", "diagnose"]

GRACE_S: Final = 1.5  # how long to wait before calling silence a problem
STALE_S: Final = 0.5
FIRST_LOG_S: Final = 3.0  # the client logs its first diagnosis this long after start


@dataclass(frozen=True, slots=True)
class ClientSetup:
    """How the client was configured (what the diagnosis compares the server's answer with)."""

    server_host: str
    command_port: int
    data_port: int
    multicast_group: str | None
    local_interface: str


def _no_server_info(setup: ClientSetup, stats: ClientStats, running_s: float) -> list[str]:
    return [
        f"no NAT_SERVERINFO from {setup.server_host}:{setup.command_port} after "
        f"{stats.connects_sent} connect requests in {running_s:.1f} s. Likely causes: "
        "Motive is not running or streaming is off (Edit > Settings > Streaming, 'Enable'); "
        "Motive's 'Local Interface' is not the network card facing this host (it defaults to "
        "loopback); wrong server address or command port; a firewall drops UDP "
        f"{setup.command_port}/{setup.data_port}; this host's local interface "
        f"{setup.local_interface} cannot reach the server."
    ]


def _no_frames(setup: ClientSetup, stats: ClientStats) -> list[str]:
    info = stats.server_info
    lines: list[str] = []
    if setup.multicast_group is None:
        if info is not None and info.is_multicast:
            lines.append(
                f"the server streams multicast to {info.multicast_group}:{info.data_port} but "
                "this client is unicast: set Motive's 'Transmission Type' to Unicast, or give "
                "the client that multicast group."
            )
        lines.append(
            f"no frames in unicast after server info ({stats.keepalives_sent} keep-alives sent). "
            "Likely causes: Motive sends unicast frames only to clients that keep sending "
            "keep-alives (a client without them is dropped); Motive's 'Local Interface' is not "
            "the network card facing this host; a firewall drops the incoming frames."
        )
        return lines
    if info is not None and info.is_multicast is False:
        lines.append(
            "the server says it streams unicast but this client joined a multicast group: set "
            "Motive's 'Transmission Type' to Multicast, or run the client in unicast."
        )
    if info is not None and info.multicast_group not in (None, setup.multicast_group):
        lines.append(
            f"the server multicasts to {info.multicast_group}, this client joined "
            f"{setup.multicast_group}."
        )
    if info is not None and info.data_port not in (None, setup.data_port):
        lines.append(
            f"the server sends to data port {info.data_port}, this client listens on "
            f"{setup.data_port}."
        )
    lines.append(
        f"no multicast frames on {setup.multicast_group}:{setup.data_port} (joined on "
        f"{setup.local_interface}). Likely causes: the group was joined on the wrong interface "
        "(join on the address of the network card on Motive's subnet, not 0.0.0.0); Motive's "
        "'Local Interface' is not the network card facing this host; a switch or Wi-Fi access "
        "point filters multicast (no IGMP querier); a firewall drops UDP "
        f"{setup.data_port}."
    )
    return lines


def diagnose(
    setup: ClientSetup,
    stats: ClientStats,
    *,
    running_s: float,
    rigid_body_id: int | None = None,
    models: ModelDefinitions | None = None,
) -> list[str]:
    """Sentences describing what is wrong; empty when frames arrive normally. models: the
    server's model definitions, to name the rigid bodies seen."""
    lines: list[str] = []
    if running_s < GRACE_S and stats.frames == 0:
        return lines
    if stats.server_info is None and stats.frames == 0:
        lines += _no_server_info(setup, stats, running_s)
    elif stats.frames == 0:
        lines += _no_frames(setup, stats)
    elif stats.last_frame_age_s is not None and stats.last_frame_age_s > STALE_S:
        lines.append(
            f"frames stopped {stats.last_frame_age_s:.1f} s ago (last frame "
            f"{stats.last_frame_number}): Motive paused or stopped streaming, or the network "
            "dropped."
        )
    if stats.garbled:
        version = stats.server_version or "unknown"
        lines.append(
            f"{stats.garbled} datagrams did not decode as NatNet {version}: the stream's bitstream "
            "version may differ from the server info, or packets are truncated (IP fragments lost)."
        )
    if stats.undecodable_before_server_info and stats.server_info is None:
        lines.append(
            f"{stats.undecodable_before_server_info} frames arrived before any server info, so "
            "their version was unknown: the command port may be wrong or blocked."
        )
    if stats.foreign:
        source = stats.last_foreign_source
        where = f"{source[0]}:{source[1]}" if source else "unknown"
        lines.append(
            f"{stats.foreign} datagrams not from the server {stats.server_address} were dropped "
            f"(the last from {where}): if that is Motive (a second network card), give its "
            "address as the server; otherwise someone else sends NatNet to this host."
        )
    if rigid_body_id is not None and stats.frames and rigid_body_id not in stats.rigid_body_ids:
        lines.append(
            f"rigid body {rigid_body_id} is not in the frames ({_bodies_seen(stats, models)}): "
            "check the rigid body's Streaming ID in Motive and that it is enabled."
        )
    return lines


def _bodies_seen(stats: ClientStats, models: ModelDefinitions | None) -> str:
    if not stats.rigid_body_ids:
        return "the frames carry no rigid bodies"
    names = {d.id: d.name for d in models.rigid_bodies()} if models is not None else {}
    seen = ", ".join(
        f"{i} {names[i]!r}" if i in names else str(i) for i in stats.rigid_body_ids
    )
    return f"streaming ids seen: {seen}"
