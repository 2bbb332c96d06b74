"""Seeded round trips writer -> reader for every version, and the 4.1 precision-timestamp layout."""

from __future__ import annotations

import random

import pytest

from drivers.natnet.frame import FrameOfData, RigidBody
from drivers.natnet.frame_codec import read_frame, write_frame
from drivers.natnet.messages import (
    ConnectForm,
    ConnectRequest,
    Request,
    Response,
    ServerInfo,
    decode_packet,
    encode_connect,
    encode_packet,
    encode_request,
    encode_response,
    encode_server_info,
)
from drivers.natnet.models import (
    AssetDescription,
    AssetMarkerDescription,
    CameraDescription,
    Description,
    DeviceDescription,
    ForcePlateDescription,
    MarkerSetDescription,
    ModelDefinitions,
    RigidBodyDescription,
    SkeletonDescription,
    UnknownDescription,
)
from drivers.natnet.models_codec import read_model_definitions, write_model_definitions
from drivers.natnet.protocol import SUPPORTED_VERSIONS, MessageId, NatNetVersion
from tests.natnet.conftest import RandomContent, f32

FRAMES_PER_VERSION = 900  # x 12 versions = 10,800 frames


def test_ten_thousand_random_frames_round_trip_in_every_version() -> None:
    """Counts what actually round-tripped (issue 9: this used to assert arithmetic on the
    constants): frames whose decode equals the original, per version, and how many of them
    carried rigid bodies, so an empty or shrunken stream of frames cannot pass."""
    round_tripped: dict[str, int] = {}
    with_bodies = 0
    for version in SUPPORTED_VERSIONS:
        content = RandomContent(seed=1000 + version.major * 100 + version.minor)
        for _ in range(FRAMES_PER_VERSION):
            frame = content.frame(version)
            packet = encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, version))
            decoded = decode_packet(packet, version)
            assert decoded == frame, f"NatNet {version}: frame {frame.frame_number} differs"
            round_tripped[str(version)] = round_tripped.get(str(version), 0) + 1
            with_bodies += bool(frame.rigid_bodies)
    assert set(round_tripped) == {str(v) for v in SUPPORTED_VERSIONS}
    assert sum(round_tripped.values()) >= 10_000
    assert with_bodies >= 5_000  # about three in four frames carry 1 to 3 bodies


def rigid_body_description(c: RandomContent, v: NatNetVersion) -> RigidBodyDescription:
    n = c.rng.randint(0, 4) if v.at_least(3, 0) else 0
    return RigidBodyDescription(
        c.name(),
        c.rng.randint(0, 99),
        c.rng.randint(-1, 9),
        c.vec3(),
        (c.num(), c.num(), c.num(), c.num()) if v.at_least(4, 2) else (0.0, 0.0, 0.0, 1.0),
        tuple(c.vec3() for _ in range(n)),
        tuple(c.rng.randint(0, 9) for _ in range(n)),
        tuple(c.name() for _ in range(n)) if v.at_least(4, 0) else (),
    )


def random_models(c: RandomContent, v: NatNetVersion) -> ModelDefinitions:
    r = c.rng
    datasets: list[Description] = []
    for _ in range(r.randint(0, 6)):
        kind = r.randint(0, 7 if v.at_least(4, 1) else 5)
        if kind == 0:
            datasets.append(
                MarkerSetDescription(c.name(), tuple(c.name() for _ in range(r.randint(0, 3))))
            )
        elif kind == 1:
            datasets.append(rigid_body_description(c, v))
        elif kind == 2:
            bones = tuple(rigid_body_description(c, v) for _ in range(r.randint(0, 3)))
            datasets.append(SkeletonDescription(c.name(), r.randint(0, 9), bones))
        elif kind == 3:
            datasets.append(
                ForcePlateDescription(
                    r.randint(0, 9),
                    c.name(),
                    c.num(),
                    c.num(),
                    c.vec3(),
                    tuple(c.num() for _ in range(144)),
                    tuple(c.num() for _ in range(12)),
                    r.randint(0, 3),
                    r.randint(0, 3),
                    (c.name(), c.name()),
                )
            )
        elif kind == 4:
            datasets.append(
                DeviceDescription(r.randint(0, 9), c.name(), c.name(), 1, 2, (c.name(),))
            )
        elif kind == 5:
            datasets.append(
                CameraDescription(c.name(), c.vec3(), (c.num(), c.num(), c.num(), c.num()))
            )
        elif kind == 6:
            markers = tuple(
                AssetMarkerDescription(
                    c.name(), r.randint(0, 9), c.vec3(), c.num(), r.randint(0, 255)
                )
                for _ in range(r.randint(0, 3))
            )
            bodies = tuple(rigid_body_description(c, v) for _ in range(r.randint(0, 2)))
            datasets.append(AssetDescription(c.name(), 1, r.randint(0, 9), bodies, markers))
        else:
            datasets.append(
                UnknownDescription(
                    r.randint(7, 99), bytes(r.randint(0, 255) for _ in range(r.randint(0, 20)))
                )
            )
    return ModelDefinitions(tuple(datasets))


@pytest.mark.parametrize("version", SUPPORTED_VERSIONS, ids=str)
def test_random_model_definitions_round_trip(version: NatNetVersion) -> None:
    content = RandomContent(seed=7 + version.minor)
    for _ in range(150):
        models = random_models(content, version)
        assert read_model_definitions(write_model_definitions(models, version), version) == models


def test_unknown_description_is_skipped_by_its_size_in_4_1() -> None:
    v = NatNetVersion(4, 1)
    models = ModelDefinitions(
        (UnknownDescription(42, b"\x01\x02\x03"), MarkerSetDescription("m", ("a",)))
    )
    decoded = read_model_definitions(write_model_definitions(models, v), v)
    assert decoded.datasets[1] == MarkerSetDescription("m", ("a",))


def test_unknown_description_before_4_1_keeps_what_came_before() -> None:
    v = NatNetVersion(3, 0)
    payload = write_model_definitions(ModelDefinitions((MarkerSetDescription("m", ("a",)),)), v)
    payload = (2).to_bytes(4, "little") + payload[4:] + (42).to_bytes(4, "little") + b"junk"
    decoded = read_model_definitions(payload, v)
    assert decoded.datasets == (MarkerSetDescription("m", ("a",)),) and not decoded.complete


@pytest.mark.parametrize("version", [NatNetVersion(4, 1), NatNetVersion(4, 2)], ids=str)
def test_precision_timestamp_does_not_swallow_frame_params(version: NatNetVersion) -> None:
    """From NatNet 4.1 a precision timestamp precedes the params (deploy/MOTIVE.md, section 10):
    the official 4.3 sample and PyPI natnet read the params from the precision seconds; ours
    must not."""
    body = RigidBody(1, (f32(0.5), 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0, 1)
    frame = FrameOfData(
        77,
        rigid_bodies=(body,),
        timestamp_s=12.5,
        mid_exposure_ticks=1,
        data_received_ticks=2,
        transmit_ticks=3,
        precision_s=123,
        precision_fraction=456,
        params=0x0002,
        version=version,
    )
    payload = write_frame(frame, version)
    # The tail is: ... 3 x u64, precision u32 u32, params i16, EOD i32.
    assert payload[-14:-6] == (123).to_bytes(4, "little") + (456).to_bytes(4, "little")
    decoded = read_frame(payload, version)
    assert (decoded.precision_s, decoded.precision_fraction, decoded.params) == (123, 456, 2)
    assert decoded.models_changed and decoded.rigid_bodies[0].tracking_valid


def test_4_0_has_no_precision_timestamp() -> None:
    v40, v41 = NatNetVersion(4, 0), NatNetVersion(4, 1)
    frame = FrameOfData(1, params=3, precision_s=9, precision_fraction=9, version=v40)
    payload = write_frame(frame, v40)
    decoded = read_frame(payload, v40)
    assert decoded.params == 3 and decoded.precision_s is None
    assert (
        len(write_frame(frame, v41)) - len(payload) == 4 + 8 * 4 + 8
    )  # asset count, 8 size prefixes, precision


@pytest.mark.parametrize("form", list(ConnectForm))
def test_connect_forms_round_trip(form: ConnectForm) -> None:
    request = ConnectRequest(
        form,
        "Ping"
        if form in (ConnectForm.PING, ConnectForm.PYTHON)
        else "qbotd"
        if form is not ConnectForm.EMPTY
        else "",
        *(
            ((4, 2, 0, 0), (4, 2, 0, 0), True, (4, 1, 0, 0))
            if form in (ConnectForm.SENDER_OPTIONS, ConnectForm.PYTHON)
            else ()
        ),
    )
    if form is ConnectForm.SENDER:
        request = ConnectRequest(form, "NatNetLib", (3, 0, 0, 0), (3, 0, 0, 0))
    packet = encode_connect(request)
    expected_size = {
        ConnectForm.EMPTY: 0,
        ConnectForm.PING: 5,
        ConnectForm.SENDER: 264,
        ConnectForm.SENDER_OPTIONS: 273,
        ConnectForm.PYTHON: 271,
    }[form]
    assert len(packet) - 4 == expected_size
    assert decode_packet(packet, NatNetVersion(4, 1)) == request


def decoded_response(packet: bytes, version: NatNetVersion) -> Response:
    response = decode_packet(packet, version)
    assert isinstance(response, Response)
    return response


def test_server_info_requests_and_responses_round_trip() -> None:
    rng = random.Random(3)
    for _ in range(200):
        info = ServerInfo(
            "Motive",
            (3, 1, 0, 0),
            (rng.randint(2, 4), rng.randint(0, 9), 0, 0),
            rng.randint(1, 2**63),
            rng.randint(0, 65535),
            rng.random() < 0.5,
            "239.255.42.99",
        )
        assert decode_packet(encode_server_info(info), NatNetVersion(4, 1)) == info
    v = NatNetVersion(4, 1)
    request = decode_packet(encode_request("FrameRate"), v)
    assert isinstance(request, Request) and request.command == "FrameRate"
    assert decoded_response(encode_response(120.0), v).as_float32() == 120.0
    assert decoded_response(encode_response(7), v).as_int32() == 7
    assert decoded_response(encode_response("Bitstream,4.1"), v).as_text() == "Bitstream,4.1"
