"""Where the robots of ``qbotd sim --robots N`` stand and what each tracks: the formation.

``follow`` (the default): N robots evenly around one circle, following each other. Robot k
(1-based) starts at the single robot's start pose turned about the origin by
phi_k = 2 pi (k - 1) / N and tracks the same circle turned by phi_k: it is the single robot's
run seen in a frame turned by phi_k. The daemon keeps the shipped table and sees the world
through ``[natnet] frame_rotation_rad = -phi_k`` (the pose URL's ``rotation=``): the
unicycle's kinematics, the law u = C u*(t) - K(t) (x - x*(t)) and every limit (wheel
speeds, curvature) are the same in a turned frame, so each robot's error dynamics are
exactly the single robot's (gains/README.md: on a circle they are time-invariant in the
robot's frame; turning the frame changes nothing in it). The ``running`` instants are
shared, so the phases stay 2 pi / N apart: neighbours are 2 r sin(pi / N) apart on the
circle (0.71 m for 4 robots on r = 0.5 m).

``concentric``: robot k tracks the k-th smallest shipped circle table (gains/tables) from
(0.8 r_k, 0, pi/2), both turned by phi_k as in ``follow``. The circles have
different periods, so the robots pass each other; the closest approach is the smallest
gap between neighbouring radii.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, Literal

from gains import GainTable
from gains.trajectories import Circle

__all__ = [
    "CONCENTRIC_TABLES", "FORMATIONS", "Formation", "FormationError", "RobotPlan",
    "default_start", "plan_fleet", "rotate_pose",
]  # fmt: skip

Formation = Literal["follow", "concentric"]
FORMATIONS: Final[tuple[Formation, ...]] = ("follow", "concentric")
# The shipped circles of distinct radii, smallest first (gains/tables).
CONCENTRIC_TABLES: Final = (
    "builtin:circle_r0.2_T3.6",
    "builtin:circle_r0.5_T9",
    "builtin:circle_r1.0_T18",
    "builtin:circle_r1.25_T22",
)
START_INSIDE: Final = 0.8  # the thesis's start, (0.4, 0) on r = 0.5: 0.8 r from the centre


class FormationError(ValueError):
    """A formation that cannot be built; the message names the flag."""


@dataclass(frozen=True, slots=True)
class RobotPlan:
    """One robot of the fleet.

    robot_id: its zenoh id (``[daemon] robot_id``); rigid_body_id: its body in the stream;
    table: the gain table it runs; start_pose: (x_m, y_m, theta_rad) in the lab frame;
    frame_rotation_rad: its daemon's ``[natnet] frame_rotation_rad`` (the lab frame turned
    into the frame its table is written in).
    """

    robot_id: str
    rigid_body_id: int
    table: str
    start_pose: tuple[float, float, float]
    frame_rotation_rad: float = 0.0


def rotate_pose(
    pose: tuple[float, float, float], angle_rad: float
) -> tuple[float, float, float]:
    """``pose`` turned about the origin by ``angle_rad`` (position and heading)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    x, y, theta = pose
    return (c * x - s * y, s * x + c * y, theta + angle_rad)


def default_start(table: GainTable) -> tuple[float, float, float]:
    """The single robot's start for ``table``: (0.8 r, 0, pi/2) on a circle, else x*(0)."""
    ref = table.reference
    if isinstance(ref, Circle):
        return (START_INSIDE * ref.radius_m, 0.0, 0.5 * math.pi)
    (x, y, theta), _ = table.nominal_floats_at(0.0)
    return (x, y, theta)


def plan_fleet(
    n: int,
    formation: Formation,
    *,
    table: str,
    start_pose: tuple[float, float, float],
    ids: tuple[str, ...] | None = None,
) -> tuple[RobotPlan, ...]:
    """The N robots of ``formation``. ``table`` and ``start_pose`` are the single robot's
    (``follow``); ``ids`` the robot ids (default qbot1 ... qbotN)."""
    if n < 1:
        raise FormationError(f"--robots must be at least 1, got {n}")
    names = ids if ids is not None else tuple(f"qbot{k}" for k in range(1, n + 1))
    if len(names) != n or len(set(names)) != n:
        raise FormationError(f"--id: {n} distinct robot ids needed, got {list(names)}")
    phases = [2.0 * math.pi * k / n for k in range(n)]
    if formation == "follow":
        return tuple(
            RobotPlan(name, k + 1, table, rotate_pose(start_pose, phi), -phi if phi else 0.0)
            for k, (name, phi) in enumerate(zip(names, phases, strict=True))
        )
    if formation == "concentric":
        if n > len(CONCENTRIC_TABLES):
            raise FormationError(
                f"--formation concentric: at most {len(CONCENTRIC_TABLES)} robots (one per "
                f"shipped circle radius), got --robots {n}"
            )
        plans = []
        for k, (name, phi) in enumerate(zip(names, phases, strict=True)):
            spec = CONCENTRIC_TABLES[k]
            radius_m = float(spec.split("_r", 1)[1].split("_", 1)[0])
            start = (START_INSIDE * radius_m, 0.0, 0.5 * math.pi)
            turn = -phi if phi else 0.0
            plans.append(RobotPlan(name, k + 1, spec, rotate_pose(start, phi), turn))
        return tuple(plans)
    raise FormationError(f"--formation must be one of {', '.join(FORMATIONS)}, got {formation!r}")
