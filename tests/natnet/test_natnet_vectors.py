"""Golden tests: every real Motive vector decodes to its reference and re-serialises exactly."""

from __future__ import annotations

import math
import struct
from typing import Any

import pytest

from drivers.natnet.frame import FrameOfData, RigidBody
from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import (
    ConnectRequest,
    EchoRequest,
    EchoResponse,
    RawMessage,
    ServerInfo,
    decode_packet,
    encode_connect,
    encode_echo_request,
    encode_echo_response,
    encode_packet,
    encode_server_info,
)
from drivers.natnet.models import MarkerSetDescription, ModelDefinitions, RigidBodyDescription
from drivers.natnet.models_codec import write_model_definitions
from drivers.natnet.protocol import MessageId, NatNetVersion
from tests.natnet.conftest import VECTORS, vector_version

BIN_VECTORS = sorted(p.relative_to(VECTORS).as_posix() for p in VECTORS.glob("*/*.bin"))


def close(a: Any, b: Any) -> bool:
    """Deep equality with float32 tolerance."""
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(a, b, rel_tol=2e-6, abs_tol=1e-9)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(close(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(close(a[k], b[k]) for k in a)
    return bool(a == b)


def body_as_reference(body: RigidBody, version: NatNetVersion) -> dict[str, Any]:
    out: dict[str, Any] = {"id": body.id, "pos": body.position, "q": body.orientation}
    if not version.at_least(3, 0):
        out |= {"mpos": body.marker_positions, "mid": body.marker_ids, "msize": body.marker_sizes}
    out["err"] = body.mean_error
    if body.params is not None:
        out["params"] = body.params
    return out


def frame_as_reference(frame: FrameOfData, version: NatNetVersion) -> dict[str, Any]:
    """Our decode in the shape of decoded_reference.json."""
    out: dict[str, Any] = {
        "natnet_version": str(version),
        "frame": frame.frame_number,
        "markersets": [[m.name, list(m.markers)] for m in frame.marker_sets],
        "other": list(frame.unlabeled_markers),
        "rbs": [body_as_reference(b, version) for b in frame.rigid_bodies],
        "skel": [[s.id, [body_as_reference(b, version) for b in s.bones]] for s in frame.skeletons],
        "lm": [
            [
                m.id,
                m.position,
                m.size,
                *([m.params] if m.params is not None else []),
                *([m.residual] if m.residual is not None else []),
            ]
            for m in frame.labeled_markers
        ],
    }
    if version.at_least(2, 9):
        out["fp"] = [[d.id, d.channels] for d in frame.force_plates]
    if version.at_least(3, 0):
        out["dev"] = [[d.id, d.channels] for d in frame.devices]
    if frame.latency is not None:
        out["latency"] = frame.latency
    out |= {"tc": frame.timecode, "tcsub": frame.timecode_subframe}
    if frame.timestamp_s is not None:
        out["ts"] = frame.timestamp_s
    if frame.mid_exposure_ticks is not None:
        out |= {
            "mid": frame.mid_exposure_ticks,
            "recv": frame.data_received_ticks,
            "tx": frame.transmit_ticks,
        }
    if frame.params is not None:
        out["params"] = frame.params
    out["eod"] = 0
    return out


def models_as_reference(models: ModelDefinitions) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    for d in models.datasets:
        if isinstance(d, RigidBodyDescription):
            out.append(
                {
                    "type": 1,
                    "name": d.name,
                    "id": d.id,
                    "parent_id": d.parent_id,
                    "offset": d.offset,
                    "marker_positions": d.marker_positions,
                    "active_labels": d.marker_labels,
                }
            )
        else:
            assert isinstance(d, MarkerSetDescription)
            out.append({"type": 0, "markerset": d.name, "marker_names": list(d.marker_names)})
    return out


@pytest.mark.parametrize("name", BIN_VECTORS)
def test_vector_decodes_to_reference(name: str, reference: dict[str, Any]) -> None:
    data = (VECTORS / name).read_bytes()
    expected = reference[name]
    version = vector_version(name)
    message = decode_packet(data, version)
    if isinstance(message, FrameOfData):
        assert close(frame_as_reference(message, version), expected)
        return
    assert data[0] == expected["message_id"]
    assert struct.unpack_from("<H", data, 2)[0] == expected["n_data_bytes"]
    if isinstance(message, ServerInfo | ConnectRequest):
        assert (message.name, list(message.app_version), list(message.natnet_version)) == (
            expected["name"],
            expected["app_version"],
            expected["natnet_version"],
        )
    if isinstance(message, ServerInfo) and message.high_res_clock_hz is not None:
        assert (
            message.high_res_clock_hz,
            message.data_port,
            message.is_multicast,
            message.multicast_group,
        ) == (
            expected["high_res_clock_frequency"],
            expected["data_port"],
            expected["is_multicast"],
            expected["multicast_group"],
        )
    elif isinstance(message, EchoRequest):
        assert message.client_timestamp == expected["client_timestamp"]
    elif isinstance(message, EchoResponse):
        assert (message.client_timestamp, message.server_ticks) == (
            expected["echoed_client_timestamp"],
            expected["server_high_res_ticks"],
        )
    elif isinstance(message, ModelDefinitions):
        assert close(models_as_reference(message), expected["datasets"])
    elif isinstance(message, RawMessage):
        assert message.message_id == MessageId.REQUEST_MODEL_DEF


@pytest.mark.parametrize(
    "name", [n for n in BIN_VECTORS if "mocapframe" in n or n.endswith(("-001.bin", "-002.bin"))]
)
def test_frames_reserialise_byte_for_byte(name: str) -> None:
    data = (VECTORS / name).read_bytes()
    version = vector_version(name)
    frame = decode_packet(data, version)
    assert isinstance(frame, FrameOfData)
    assert encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, version)) == data


def test_model_definitions_reserialise_byte_for_byte() -> None:
    data = (VECTORS / "python_natnet_v3/modeldef_packet_v3.bin").read_bytes()
    models = decode_packet(data, NatNetVersion(3, 0))
    assert isinstance(models, ModelDefinitions)
    assert (
        encode_packet(MessageId.MODEL_DEF, write_model_definitions(models, NatNetVersion(3, 0)))
        == data
    )


@pytest.mark.parametrize(
    "name",
    [
        "python_natnet_v3/serverinfo_packet_v3.bin",
        *(n for n in BIN_VECTORS if n.endswith("-000.bin")),
    ],
)
def test_server_info_reserialises_with_name_tail_zero_filled(name: str) -> None:
    data = bytearray((VECTORS / name).read_bytes())
    info = decode_packet(bytes(data), NatNetVersion(3, 0))
    assert isinstance(info, ServerInfo)
    name_end = 4 + data[4:260].index(0)
    data[name_end:260] = bytes(260 - name_end)
    assert encode_server_info(info) == bytes(data)


def test_connect_discovery_and_echo_reserialise() -> None:
    for name, message_id in (
        ("connect_packet_v3.bin", MessageId.CONNECT),
        ("discovery_packet_v3.bin", MessageId.DISCOVERY),
    ):
        data = (VECTORS / "python_natnet_v3" / name).read_bytes()
        request = decode_packet(data, NatNetVersion(3, 0))
        assert isinstance(request, ConnectRequest)
        assert encode_connect(request, message_id) == data
    assert (
        encode_echo_request(278554190)
        == (VECTORS / "python_natnet_v3/echorequest_packet_v3.bin").read_bytes()
    )
    assert (
        encode_echo_response(278554190, 1416498545924)
        == (VECTORS / "python_natnet_v3/echoresponse_packet_v3.bin").read_bytes()
    )


def test_yaw_of_the_real_v3_frame() -> None:
    from drivers.pose.projection import GroundProjection

    frame = decode_packet(
        (VECTORS / "python_natnet_v3/mocapframe_packet_v3.bin").read_bytes(), NatNetVersion(3, 0)
    )
    assert isinstance(frame, FrameOfData)
    body = frame.rigid_body(2)
    assert body is not None and body.tracking_valid
    pose = GroundProjection().project(body.position, body.orientation)
    assert pose is not None
    assert math.degrees(pose.theta_rad) == pytest.approx(-61.3015, abs=1e-3)
    assert (pose.x_m, pose.y_m) == pytest.approx((0.1744466, 0.7343040), abs=1e-6)
