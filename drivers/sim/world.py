"""WorldSim: one DiffDrivePlant stepped in real time, driven through a simulated Kobuki
firmware on a pseudo-terminal and observed through a simulated Motive server on UDP.

The daemon under test talks to it only through bytes: the Kobuki serial protocol on the
pty and NatNet on loopback. The plant is self-clocked (it advances to the monotonic clock
whenever the firmware commands or samples it and whenever Motive reads its pose), so the
simulator has no thread of its own stepping it: two threads wake, the firmware's at 50 Hz
and Motive's at the mocap rate. The plant carries the lab's imperfections on request: a
forward-speed scale error (the thesis's robot drove wider circles than commanded), a
turn-rate scale error, actuation latency, a late start, pose and angle noise, lost mocap
frames, and periodic floor bumps that kick the measured pose for a moment.

With ``truth_log`` the true pose is kept at every mocap frame read, and with
``pickup_log`` the firmware's command pickups; both are written on :meth:`WorldSim.stop`
(``drivers.sim.tracklog``), for the job to judge the run on the truth.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from drivers.hal import Pose2D
from drivers.kobuki.commands import BaseControl
from drivers.kobuki.firmware import KobukiFirmware
from drivers.natnet.sim.faults import FaultOptions
from drivers.natnet.sim.server import MotiveServer
from drivers.plant import DiffDrivePlant, PlantParams
from drivers.sim.tracklog import TrackLog, write_floats

__all__ = ["WorldParams", "WorldSim"]

logger = logging.getLogger(__name__)

# Stalls of one vCPU seen on the shared 2-core machine beside two hogs: 100-150 ms.
DEFAULT_STANDBY_S: Final = 0.3
# How long start() waits for the standby pacers by default (a Python start-up, 0.2 s of
# CPU; the READY line's limit, qbotd.sim.world_job.READY_TIMEOUT_S, is 15 s)
PACER_START_S: Final = 5.0
# Its bound: the world's own start and the pacers' must end before the READY line's limit.
MAX_PACER_START_S: Final = 10.0


@dataclass(frozen=True, slots=True)
class WorldParams:
    """Everything the world simulator can be asked to model.

    link_path: where the Kobuki pty symlink goes. command_port/data_port: the Motive
    server's UDP ports on ``host`` (0 picks free ports). natnet_version, mocap_rate_hz,
    rigid_body_id: the stream. start_pose: where the robot stands. wheel_base_m: the
    plant's real axle (the firmware decodes commands with 0.230 m; 0.235 is Quanser's figure).
    forward_speed_scale, omega_scale, actuation_latency_s, start_delay_s: plant
    imperfections (the actuation latency is applied exactly, by the plant).
    kobuki_latency_s: the firmware's own command latency (it holds a command until its
    first 20 ms tick past the latency, so it is quantised to that tick; the real base has
    about 0.2 s). pose_noise_m, pose_noise_rad: mocap noise. drop_fraction: the share of
    mocap frames lost on the wire. bump_period_s, bump_duration_s, bump_m, bump_rad: every
    period the measured pose jumps sideways and turns for a moment (floor steps, marker
    wobble). seed: for every random choice. truth_log, pickup_log: files written on stop
    (see the module docstring), or None. standby_s: how long the firmware's standby pacer
    may stand in for a stalled simulator process (drivers.kobuki.standby_slot; 0: none).
    pacer_start_s: how long ``start`` waits for every pacer to serve, then warns and goes
    on (0: it does not wait).
    """

    link_path: str
    command_port: int = 0
    data_port: int = 0
    host: str = "127.0.0.1"
    multicast_group: str | None = None
    natnet_version: tuple[int, int] = (4, 1)
    mocap_rate_hz: float = 120.0
    mocap_latency_s: float = 0.005
    rigid_body_id: int = 1
    start_pose: Pose2D = Pose2D(0.4, 0.0, math.pi / 2)
    wheel_base_m: float = 0.230
    forward_speed_scale: float = 1.0
    omega_scale: float = 1.0
    actuation_latency_s: float = 0.0
    start_delay_s: float = 0.0
    kobuki_latency_s: float = 0.0
    pose_noise_m: float = 0.0
    pose_noise_rad: float = 0.0
    drop_fraction: float = 0.0
    bump_period_s: float = 0.0
    bump_duration_s: float = 0.03
    bump_m: float = 0.005
    bump_rad: float = 0.02
    seed: int = 0
    truth_log: str | None = None
    pickup_log: str | None = None
    standby_s: float = DEFAULT_STANDBY_S
    pacer_start_s: float = PACER_START_S


class WorldSim:
    """Start, fault and stop the simulated world; see :class:`WorldParams`.

    others: more robots in the same world (a fleet): each its own plant behind its own
    firmware and pty, streamed as its own rigid body in every frame of this world's Motive
    server (their own servers are never started). Started, stopped and logged with it.
    """

    def __init__(self, params: WorldParams, others: Sequence[WorldSim] = ()) -> None:
        self.others = tuple(others)
        self.params = params
        self.plant = DiffDrivePlant(
            PlantParams(
                wheel_base_m=params.wheel_base_m,
                forward_speed_scale=params.forward_speed_scale,
                omega_scale=params.omega_scale,
                actuation_latency_s=params.actuation_latency_s,
                start_delay_s=params.start_delay_s,
            ),
            pose=params.start_pose,
            clock=time.monotonic,
        )
        self.firmware = KobukiFirmware(
            self.plant,
            link_path=params.link_path,
            step_plant=False,
            command_latency_s=params.kobuki_latency_s,
            seed=params.seed,
            standby_s=params.standby_s,
        )
        self.motive = MotiveServer(
            self._measured_pose,
            command_port=params.command_port,
            data_port=params.data_port,
            multicast_group=params.multicast_group,
            host=params.host,
            version=params.natnet_version,
            rate_hz=params.mocap_rate_hz,
            rigid_body_id=params.rigid_body_id,
            latency_s=params.mocap_latency_s,
            more_bodies=[(o.params.rigid_body_id, o._measured_pose) for o in self.others],
            seed=params.seed,
            faults=FaultOptions(
                position_noise_m=params.pose_noise_m,
                angle_noise_rad=params.pose_noise_rad,
                drop_probability=params.drop_fraction,
            ),
        )
        self._start_s = 0.0
        # Appended by the Motive thread only (in _measured_pose), written after it stops.
        self._track = TrackLog() if params.truth_log else None

    def start(self) -> None:
        """Start the firmware's pty and the Motive server (the plant's clock already runs),
        and wait, at most ``pacer_start_s``, for every base's standby pacer to serve: a run
        that began before would have its base uncovered while the pacer's Python starts
        (seen: two runs of four faulted in their first 1.5 s beside CPU hogs)."""
        self._start_s = time.monotonic()
        robots = (self, *self.others)
        for robot in robots:
            robot._start_s = self._start_s
            robot.firmware.start()
        self.motive.start()
        limit_s = self.params.pacer_start_s
        deadline = time.monotonic() + limit_s
        for robot in robots if limit_s > 0.0 else ():
            standby = robot.firmware.standby
            while standby.pacer_pid is not None and not standby.ready:
                if time.monotonic() > deadline:
                    logger.warning("simulated base of rigid body %d: its standby pacer did"
                                   " not serve within %g s", robot.params.rigid_body_id,
                                   limit_s)  # fmt: skip
                    return
                time.sleep(0.01)

    def stop(self) -> None:
        """Stop everything, remove the pty link, and write the logs asked for."""
        self.motive.stop()
        for robot in (self, *self.others):
            robot.firmware.stop()
            robot._report_gaps()
            robot._write_logs()

    def _report_gaps(self) -> None:
        """Say so when the simulated base itself went quiet (its process was stalled), so a
        daemon's "feedback silent" fault is put down to the simulator, not the daemon."""
        gaps = self.firmware.packet_gaps()
        covered, past = self.firmware.standby.sent, self.firmware.standby.stolen
        if covered:
            logger.info(
                "simulated base of rigid body %d: its standby pacer sent %d packet(s) while"
                " the simulator's process was stalled (%d past a firmware thread stopped in"
                " the slot's hold, %d of the firmware's own dropped as older)",
                self.params.rigid_body_id, covered, past, self.firmware.standby.dropped,
            )  # fmt: skip
        if gaps.over:
            logger.warning(
                "simulated base of rigid body %d: %d gap(s) longer than %.0f ms between"
                " packets, the longest %.0f ms ending %.2f s into the run (its tick began"
                " %.0f ms late): the simulator's process was stalled, the base's silence was real",
                self.params.rigid_body_id, gaps.over, gaps.over_s * 1000, gaps.longest_s * 1000,
                gaps.at_s - self._start_s, gaps.start_late_s * 1000,
            )  # fmt: skip

    def _write_logs(self) -> None:
        params = self.params
        try:
            if self._track is not None and params.truth_log:
                self._track.write(params.truth_log)
            if params.pickup_log:
                write_floats(params.pickup_log, [v for row in self.pickups() for v in row])
        except OSError as exc:
            logger.warning("cannot write the world's logs: %s", exc)

    def pickups(self) -> list[tuple[float, int, int]]:
        """The firmware's command pickups: (read stamp, speed mm/s, radius mm) of the base
        control that took effect at each read (of several read at once, the last)."""
        taken: dict[float, tuple[float, int, int]] = {}
        for r in self.firmware.received():
            if isinstance(r.command, BaseControl):
                taken[r.stamp_s] = (r.stamp_s, r.command.speed_mmps, r.command.radius_mm)
        return sorted(taken.values())

    def __enter__(self) -> WorldSim:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.stop()

    @property
    def device_path(self) -> str | None:
        """The pty device the firmware serves."""
        return self.firmware.device_path

    @property
    def command_port(self) -> int:
        """The Motive server's bound command port."""
        return self.motive.command_address[1]

    def base_url(self) -> str:
        """The driver URL of the simulated base (``qbotd``'s ``[drivers] base``)."""
        return f"kobuki://{Path(self.params.link_path).absolute()}?connect_timeout_s=5"

    def pose_url(self, rigid_body_id: int | None = None) -> str:
        """The driver URL of the simulated mocap (``[drivers] pose``): unicast on loopback,
        this world's rigid body (or ``rigid_body_id``, one of its fleet's)."""
        body = self.params.rigid_body_id if rigid_body_id is None else rigid_body_id
        return f"natnet://127.0.0.1:{self.command_port}?body={body}&data_port=0"

    def ready_urls(self) -> str:
        """``base=<URL> pose=<URL>`` for each robot of the world, in order (the READY line)."""
        return " ".join(
            f"base={robot.base_url()} pose={self.pose_url(robot.params.rigid_body_id)}"
            for robot in (self, *self.others)
        )

    def truth(self) -> Pose2D:
        """The plant's true pose now."""
        return self.plant.state().pose

    def _measured_pose(self) -> Pose2D:
        state = self.plant.state()
        p = state.pose
        if self._track is not None:
            self._track.append(self.plant.clock_origin_s + state.time_s, p)
        params = self.params
        if params.bump_period_s > 0.0:
            phase_s = (time.monotonic() - self._start_s) % params.bump_period_s
            if phase_s < params.bump_duration_s:
                c, s = math.cos(p.theta_rad), math.sin(p.theta_rad)
                return Pose2D(
                    p.x_m - s * params.bump_m,
                    p.y_m + c * params.bump_m,
                    p.theta_rad + params.bump_rad,
                )
        return p
