"""What the simulated Motive sees: one rigid body (or a fleet of them), its descriptions and
its frames."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

from drivers.hal import Pose2D
from drivers.natnet.frame import FrameOfData, RigidBody
from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import encode_packet
from drivers.natnet.models import MarkerSetDescription, ModelDefinitions, RigidBodyDescription
from drivers.natnet.protocol import FrameParams, MessageId
from drivers.natnet.sim.encoder import FrameEncoder, SceneBody
from drivers.natnet.sim.faults import Faults
from drivers.natnet.sim.truth import TruthReader, motive_pose

__all__ = ["Scene"]

MODELS_CHANGED_FRAMES: Final = 3
MARKERS_IN_BODY: Final = (
    (0.08, 0.0, 0.0),
    (-0.06, 0.0, 0.06),
    (-0.06, 0.0, -0.06),
    (0.0, 0.05, 0.0),
)
PRECISION_EPOCH_S: Final = 1_700_000_000
MEAN_ERROR_M: Final = 0.0002
_MODELS_CHANGED: Final = int(FrameParams.MODELS_CHANGED)


class Scene:
    """One tracked rigid body: builds its frames (with faults applied) and descriptions.

    Frame times map to the wire as: timestamp = t_s; mid-exposure = (t_s + 1) * clock ticks;
    transmit = mid-exposure + latency_s; the precision (PTP) clock = epoch + t_s.

    more_bodies: further rigid bodies in every frame (a fleet), as (id, truth reader): each
    is read at the frame's send time and taken back to its exposure time like the first,
    with the same noise; the first body's faults (dropouts, removal) apply to it alone.
    A frame with more bodies is built by ``write_frame`` (not the one-body fast pack).
    """

    def __init__(
        self,
        faults: Faults,
        *,
        rigid_body_id: int,
        rigid_body_name: str,
        height_m: float,
        latency_s: float,
        clock_hz: int,
        more_bodies: Sequence[tuple[int, TruthReader]] = (),
    ) -> None:
        self.faults = faults
        self.rigid_body_id, self.rigid_body_name = rigid_body_id, rigid_body_name
        self._height_m, self._latency_s, self._clock_hz = height_m, latency_s, clock_hz
        self._received_ticks = int(0.6 * latency_s * clock_hz)
        self._transmit_ticks = int(latency_s * clock_hz)
        self._last_valid_pose: Pose2D | None = None
        self._models_changed_left = 0
        self._more = tuple(more_bodies)

    def set_removed(self, removed: bool) -> None:
        """Take the body out of (or put it back into) frames and descriptions."""
        self.faults.removed = removed
        self._models_changed_left = MODELS_CHANGED_FRAMES

    def model_definitions(self) -> ModelDefinitions:
        """The data descriptions of the current scene."""
        names = tuple(f"Marker{i + 1}" for i in range(len(MARKERS_IN_BODY)))
        markers = MarkerSetDescription(self.rigid_body_name, names)
        ids = [] if self.faults.removed else [self.rigid_body_id]
        ids += [body_id for body_id, _ in self._more]
        bodies = tuple(
            RigidBodyDescription(
                self.rigid_body_name if i == self.rigid_body_id else f"{self.rigid_body_name}{i}",
                i, -1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), MARKERS_IN_BODY,
                (0,) * len(names), names,
            )  # fmt: skip
            for i in ids
        )
        return ModelDefinitions((*bodies, markers))

    def _body(self, t_s: float, truth: Pose2D) -> SceneBody | None:
        """The rigid body at ``t_s`` as Motive would stream it (faults applied), or None."""
        if self.faults.removed:
            return None
        valid = self.faults.tracking_valid(t_s)
        if valid or self._last_valid_pose is None:
            measured = self.faults.noisy(truth)
            if valid:
                self._last_valid_pose = measured
        else:
            measured = self._last_valid_pose  # Motive passes a stale pose with the bit clear
        position, orientation = motive_pose(measured, self._height_m)
        return (self.rigid_body_id, position, orientation, MEAN_ERROR_M, int(valid))

    def _more_body(self, body_id: int, reader: TruthReader, t_s: float) -> RigidBody:
        reader.read(t_s + self._latency_s)  # the send time, as the server reads the first
        position, orientation = motive_pose(self.faults.noisy(reader.at(t_s)), self._height_m)
        return RigidBody(body_id, position, orientation, MEAN_ERROR_M, 1)

    def _params(self) -> int:
        if self._models_changed_left > 0:
            self._models_changed_left -= 1
            return _MODELS_CHANGED
        return 0

    def _ticks(self, t_s: float) -> tuple[int, int, int]:
        mid = int(round((t_s + 1.0) * self._clock_hz))
        return mid, mid + self._received_ticks, mid + self._transmit_ticks

    @staticmethod
    def _precision(t_s: float) -> tuple[int, int]:
        whole_s = int(t_s)
        return PRECISION_EPOCH_S + whole_s, int((t_s - whole_s) * 2**32) & 0xFFFFFFFF

    def frame(self, number: int, t_s: float, truth: Pose2D) -> FrameOfData:
        """Frame ``number``, exposed at simulated time ``t_s`` with the body at ``truth``."""
        body = self._body(t_s, truth)
        bodies: tuple[RigidBody, ...] = () if body is None else (RigidBody(*body),)
        if self._more:
            bodies += tuple(self._more_body(body_id, reader, t_s) for body_id, reader in self._more)
        params = self._params()
        mid, received, transmit = self._ticks(t_s)
        precision_s, precision_fraction = self._precision(t_s)
        return FrameOfData(
            number, rigid_bodies=bodies, timestamp_s=t_s, mid_exposure_ticks=mid,
            data_received_ticks=received, transmit_ticks=transmit, precision_s=precision_s,
            precision_fraction=precision_fraction, params=params,
        )  # fmt: skip

    def packet(self, number: int, t_s: float, truth: Pose2D, encoder: FrameEncoder) -> bytes:
        """``frame``'s whole NAT_FRAMEOFDATA packet, in ``encoder``'s version, built in one
        pack (the server's path: the same faults, the same bytes as ``write_frame``)."""
        if self._more:
            frame = self.frame(number, t_s, truth)
            return encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, encoder.version))
        body = self._body(t_s, truth)
        return encoder.encode(
            number, body, timestamp_s=t_s, ticks=self._ticks(t_s),
            precision=self._precision(t_s), params=self._params(),
        )  # fmt: skip
