"""The fast decode (learned layouts, lazy readings, precomputed event bits) gives what the
full decode gives, on random valid packets and random streams; garbage raises nothing."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.hal import Pose2D
from drivers.kobuki.events import EventDetector, EventKind, KobukiEvent
from drivers.kobuki.feedback import BasicSensors, decode_feedback, encode_feedback
from drivers.kobuki.layout import LayoutCache, basic_values
from drivers.kobuki.odometry import OdometryIntegrator
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import Bumper, Buttons, Cliff, OverCurrent, WheelDrop, checksum, frame
from drivers.kobuki.sensors import SensorState, SensorSynth
from drivers.kobuki.tracker import FeedbackTracker
from drivers.plant import PlantState

# Sub-payload ids and their valid data length (the gyro's is 2 + 2 * words).
_VALID = {1: 15, 3: 3, 4: 7, 5: 6, 6: 2, 10: 4, 11: 4, 16: 16, 19: 12, 21: 13}
_STANDARD = (1, 3, 4, 5, 6, 13, 16)  # what a real base sends in almost every packet


@st.composite
def sub_payload(draw: st.DrawFn, sub_id: int | None = None, odd: bool = True) -> bytes:
    """One sub-payload: valid, or (if odd) sometimes mis-sized, unknown or a legacy version."""
    kinds = ["valid"] * 6 + ["bad_length", "unknown", "legacy"] if odd else ["valid"]
    kind = draw(st.sampled_from(kinds))
    if sub_id is None:
        sub_id = draw(st.sampled_from([*_VALID, 13]))
    if kind == "unknown":
        sub_id = draw(st.sampled_from([0, 2, 7, 8, 9, 12, 14, 15, 17, 18, 20, 22, 200]))
    if sub_id == 13 and kind in ("valid", "legacy"):
        words = 3 * draw(st.integers(0, 4))
        data = bytes([draw(st.integers(0, 255)), words]) + draw(st.binary(min_size=2 * words,
                                                                          max_size=2 * words))
    elif kind == "legacy" and sub_id in (10, 11):
        data = draw(st.binary(min_size=2, max_size=2))
    else:
        size = _VALID.get(sub_id, 5)
        if kind == "bad_length":
            size = draw(st.integers(0, 20).filter(lambda n: n != size))
        data = draw(st.binary(min_size=size, max_size=size))
    return bytes([sub_id, len(data)]) + data


@st.composite
def payload(draw: st.DrawFn) -> bytes:
    """A payload whose sub-payload chain is well formed (what the parser hands on)."""
    if draw(st.booleans()):  # the standard layout, its blocks possibly odd, maybe extras
        odd = draw(st.booleans())
        subs = [draw(sub_payload(i, odd)) for i in _STANDARD]
        subs += draw(st.lists(sub_payload(), max_size=2))
    else:
        subs = draw(st.lists(sub_payload(), min_size=1, max_size=8))
    out = b"".join(subs)
    return out[:255] if len(out) <= 255 else b"".join(subs[:3])


@settings(max_examples=1000, deadline=None)
@given(payload())
def test_a_learned_layout_reads_what_the_full_decode_reads(data: bytes) -> None:
    full = decode_feedback(data)
    layout = LayoutCache().find(data)
    if layout is None:
        return
    assert full.basic is not None and not full.unknown_ids and not full.bad_length_ids
    values = layout.unpack(data)
    assert values[:12] == basic_values(full.basic)
    if full.inertial is None:
        assert not layout.has_inertial and len(values) == 12
    else:
        assert layout.has_inertial
        assert values[12:] == (full.inertial.angle_cdeg, full.inertial.angle_rate_cdeg_s)


def test_the_firmware_packets_take_the_fast_decode() -> None:
    synth = SensorSynth(PlantState(0.0, Pose2D(0, 0, 0), 0, 0, 0, 0), seed=3,
                        plant_wheel_base_m=0.23)
    cache = LayoutCache()
    for k in range(120):  # every 50th packet carries three gyro samples, not two
        packet = synth.packet(PlantState(k * 0.02, Pose2D(0, 0, 0.01 * k), 0.0, 0.0, 0.1, 0.1),
                              SensorState(), 20)
        assert cache.find(encode_feedback(packet)) is not None


def _observed(tracker: FeedbackTracker, data: bytes, now: float) -> tuple[object, ...]:
    basic = tracker.absorb(data, now)
    return (basic and basic[:12], tracker.latest, tracker.odometry.current(),
            tracker.drain_events(), tracker.undecodable, tracker.online, tracker.last_rx_s,
            tracker.hardware_version, tracker.firmware_version, tracker.udid,
            tracker.controller_gain)


@settings(max_examples=300, deadline=None)
@given(st.lists(payload(), min_size=1, max_size=30), st.booleans(), st.data())
def test_a_stream_tracked_fast_equals_the_full_decode(
    stream: list[bytes], use_gyro: bool, data: st.DataObject
) -> None:
    fast = FeedbackTracker(OdometryIntegrator(use_gyro_heading=use_gyro), max_events=100)
    full = FeedbackTracker(OdometryIntegrator(use_gyro_heading=use_gyro), max_events=100,
                           max_layouts=0)
    now = 0.0
    for item in stream:
        now += 0.02
        repeats = data.draw(st.integers(1, 3))  # repeated layouts hit the learned ones
        for _ in range(repeats):
            assert _observed(fast, item, now) == _observed(full, item, now)


@settings(max_examples=3000, deadline=None)
@given(st.binary(max_size=300))
def test_garbage_never_raises(data: bytes) -> None:
    LayoutCache().find(data)
    tracker = FeedbackTracker(OdometryIntegrator(), max_events=10)
    tracker.absorb(data, 0.0)
    tracker.absorb(data, 0.02)
    assert tracker.latest is None or tracker.latest.received_s in (0.0, 0.02)


def _reference_events(prev: BasicSensors, basic: BasicSensors, stamp_s: float) -> list[object]:
    """The detector as it was before the fast path (enum members iterated per packet)."""
    events: list[object] = []
    fields = ((Bumper, "bumper", (EventKind.BUMPER_PRESSED, ""), (EventKind.BUMPER_RELEASED, "")),
              (Cliff, "cliff", (EventKind.CLIFF, " detected"), (EventKind.CLIFF, " cleared")),
              (WheelDrop, "wheel_drop", (EventKind.WHEEL_DROP, " dropped"),
               (EventKind.WHEEL_DROP, " raised")),
              (Buttons, "buttons", (EventKind.BUTTON, " pressed"),
               (EventKind.BUTTON, " released")),
              (OverCurrent, "over_current", (EventKind.OVERCURRENT, " tripped"),
               (EventKind.OVERCURRENT, " cleared")))
    for flag_type, name, on, off in fields:
        old, new = getattr(prev, name), getattr(basic, name)
        for member in flag_type:
            bit = str(member.name).lower()
            if new & member.value and not old & member.value:
                events.append(KobukiEvent(on[0], stamp_s, f"{bit}{on[1]}"))
            elif old & member.value and not new & member.value:
                events.append(KobukiEvent(off[0], stamp_s, f"{bit}{off[1]}"))
    if basic.charger != prev.charger:
        events.append(KobukiEvent(EventKind.CHARGER, stamp_s, f"state {basic.charger}"))
    old_v, new_v = prev.battery_dv / 10.0, basic.battery_dv / 10.0
    if new_v < 13.2 <= old_v:
        events.append(KobukiEvent(EventKind.BATTERY_CRITICAL, stamp_s, f"{new_v:.1f} V"))
    elif new_v < 14.0 <= old_v:
        events.append(KobukiEvent(EventKind.BATTERY_LOW, stamp_s, f"{new_v:.1f} V"))
    return events


@settings(max_examples=500, deadline=None)
@given(st.lists(st.tuples(*[st.integers(0, 255)] * 5, st.sampled_from([1, 3, 5, 7]),
                          st.integers(120, 170)), min_size=1, max_size=20))
def test_events_equal_the_enum_walk(readings: list[tuple[int, ...]]) -> None:
    det = EventDetector()
    prev = BasicSensors(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 255, 0)
    for k, (bumper, drop, cliff, buttons, over, charger, battery_dv) in enumerate(readings):
        # charger states outside the Charger enum, so both texts are "state N"
        basic = BasicSensors(k, bumper & 7, drop & 3, cliff & 7, 0, 0, 0, 0, buttons & 7,
                             charger, battery_dv, over & 3)
        assert det.update(basic, k * 0.02) == _reference_events(prev, basic, k * 0.02)
        prev = basic


def test_the_parser_hands_the_fast_decode_whole_packets() -> None:
    # The driver's path: parser, then tracker; a stream of firmware packets split at
    # random points decodes the same as whole packets.
    rng = random.Random(4)
    synth = SensorSynth(PlantState(0.0, Pose2D(0, 0, 0), 0, 0, 0, 0), seed=1,
                        plant_wheel_base_m=0.23)
    packets = [frame(encode_feedback(synth.packet(
        PlantState(k * 0.02, Pose2D(0, 0, 0.02 * k), 0.01 * k, 0.012 * k, 0.2, 0.24),
        SensorState(bumper=k // 10 % 2), 20))) for k in range(100)]
    stream = b"".join(packets)
    parser = PacketParser()
    fast = FeedbackTracker(OdometryIntegrator(), max_events=100)
    full = FeedbackTracker(OdometryIntegrator(), max_events=100, max_layouts=0)
    i, now = 0, 0.0
    while i < len(stream):
        cut = i + rng.randrange(1, 120)
        now += 0.01
        for item in parser.feed(stream[i:cut]):
            assert _observed(fast, item, now) == _observed(full, item, now)
        i = cut
    assert parser.stats().packets == 100


@settings(max_examples=3000, deadline=None)
@given(st.binary(max_size=600))
def test_the_checksum_is_the_xor_of_every_byte(data: bytes) -> None:
    expected = 0
    for byte in data:
        expected ^= byte
    assert checksum(data) == checksum(bytearray(data)) == expected


@st.composite
def chunks(draw: st.DrawFn) -> list[bytes]:
    """Reads of a stream of packets (valid, corrupted, with AA 55 inside) and garbage."""
    parts = []
    for item in draw(st.lists(payload().filter(lambda p: len(p) >= 3), min_size=1, max_size=6)):
        packet = bytearray(frame(item))
        if draw(st.integers(0, 4)) == 0:
            packet[draw(st.integers(2, len(packet) - 1))] ^= draw(st.integers(1, 255))
        parts.append(bytes(packet))
        if draw(st.booleans()):
            parts.append(draw(st.sampled_from([b"", b"\xaa", b"\xaa\x55", b"\x55"]))
                         + draw(st.binary(max_size=8)))
    stream = b"".join(parts)
    if draw(st.booleans()):  # one read a packet, the usual case
        return parts
    cuts = sorted(draw(st.lists(st.integers(0, len(stream)), max_size=8)))
    return [stream[a:b] for a, b in zip([0, *cuts], [*cuts, len(stream)], strict=True)]


@settings(max_examples=500, deadline=None)
@given(chunks())
def test_a_read_of_whole_packets_parses_as_the_byte_search_does(reads: list[bytes]) -> None:
    fast, search = PacketParser(), PacketParser()
    for data in reads:
        # a bytearray always takes the search; bytes of whole packets do not
        assert fast.feed(data) == search.feed(bytearray(data))
        assert fast.stats() == search.stats()
    tail = bytes(260)
    assert fast.feed(tail) == search.feed(bytearray(tail))
    assert fast.stats() == search.stats()


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32), st.lists(st.tuples(
    st.floats(-50, 50), st.floats(-9, 9), st.floats(-0.8, 0.8), st.floats(-0.8, 0.8),
    st.integers(0, 7), st.integers(0, 7), st.integers(0, 3), st.floats(0, 30),
    st.integers(1, 40)), min_size=1, max_size=60))
def test_the_firmware_packs_what_the_full_encoder_encodes(
    seed: int, steps: list[tuple[float, float, float, float, int, int, int, float, int]]
) -> None:
    start = PlantState(0.0, Pose2D(0, 0, 0), 0, 0, 0, 0)
    structured = SensorSynth(start, seed=seed, plant_wheel_base_m=0.23)
    packed = SensorSynth(start, seed=seed, plant_wheel_base_m=0.23)
    for k, (dist, theta, left, right, bumper, cliff, over, battery_v, dt_ms) in enumerate(steps):
        state = PlantState(k * 0.02, Pose2D(0, 0, theta), dist, -dist, left, right)
        sensors = SensorState(bumper=bumper, cliff=cliff, over_current=over, battery_v=battery_v)
        assert packed.payload(state, sensors, dt_ms) == encode_feedback(
            structured.packet(state, sensors, dt_ms))
