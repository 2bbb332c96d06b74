"""The Kobuki's feedback fields, bound across the three places that list them.

The packet's sub-payloads (drivers/kobuki/feedback.py, which the simulated firmware's
drivers/kobuki/sensors.py fills), the decoded state the driver keeps
(drivers/kobuki/state.py ``KobukiFeedback`` and ``KobukiHealth``) and the JSON line
``python -m drivers.kobuki.probe`` prints: a field added to one and not mapped here fails,
naming it. Renamed fields carry their unit (device units on the wire, SI in the state).
"""

from __future__ import annotations

import dataclasses
import json
import math

from drivers.kobuki import feedback as fbm
from drivers.kobuki.probe import feedback_json
from drivers.kobuki.state import KobukiFeedback, KobukiHealth, feedback_from_packet

# Every sub-payload field, to the KobukiFeedback (or KobukiHealth) field that carries it.
TO_STATE: dict[type, dict[str, str]] = {
    # the block itself, as on the wire; its battery also in volts
    fbm.BasicSensors: {
        **{f.name: "basic" for f in dataclasses.fields(fbm.BasicSensors)},
        "battery_dv": "battery_v",
    },
    fbm.Inertial: {"angle_cdeg": "heading_rad", "angle_rate_cdeg_s": "angle_rate_radps"},
    fbm.CliffAdc: {"right": "cliff_adc", "centre": "cliff_adc", "left": "cliff_adc"},
    fbm.MotorCurrent: {"left": "current_a", "right": "current_a"},
    fbm.GpInput: {"digital_in": "digital_in", "analog_in": "analog_in"},
    fbm.RawGyro: {"samples": "gyro_radps", "frame_id": "packet"},
    fbm.DockingIr: {"right": "packet", "centre": "packet", "left": "packet"},
    # once a connection: in the link's health, as text
    fbm.Version: {"major": "version", "minor": "version", "patch": "version",
                  "legacy_raw": "version"},  # fmt: skip
    fbm.Udid: {"udid0": "udid", "udid1": "udid", "udid2": "udid"},
    fbm.ControllerInfo: {"gain_type": "controller_gain", "kp": "controller_gain",
                         "ki": "controller_gain", "kd": "controller_gain"},  # fmt: skip
}
HEALTH_FIELDS = {"version": ("hardware_version", "firmware_version"), "udid": ("udid",),
                 "controller_gain": ("controller_gain",)}  # fmt: skip
# KobukiFeedback fields not taken from a sub-payload's field.
STATE_OWN = {"received_s"}
# KobukiFeedback fields the probe's line leaves out, and why.
NOT_PRINTED = {
    "digital_in": "the GP input block: the probe prints the base's own sensors",
    "analog_in": "the GP input block: the probe prints the base's own sensors",
    "gyro_radps": "raw gyro samples, 2 to 3 a packet: the heading and its rate are printed",
    "packet": "the whole decode, not JSON",
}


def names(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def test_every_sub_payload_field_is_mapped() -> None:
    subs = {
        f.type.split(" | ")[0] for f in dataclasses.fields(fbm.FeedbackPacket)
        if f.name not in ("unknown_ids", "bad_length_ids")
    }  # fmt: skip
    mapped = {cls.__name__ for cls in TO_STATE}
    assert subs == mapped, f"sub-payloads not mapped here: {sorted(subs - mapped)}"
    for cls, mapping in TO_STATE.items():
        missing = names(cls) - set(mapping)
        assert not missing, f"{cls.__name__} fields with no place in the state: {sorted(missing)}"
        assert set(mapping) <= names(cls), f"{cls.__name__}: {sorted(set(mapping) - names(cls))}"


def test_every_mapped_name_is_a_state_field_and_every_state_field_is_fed() -> None:
    state = names(KobukiFeedback)
    targets = {t for mapping in TO_STATE.values() for t in mapping.values()}
    in_health = {h for t in targets & set(HEALTH_FIELDS) for h in HEALTH_FIELDS[t]}
    assert in_health <= names(KobukiHealth), sorted(in_health - names(KobukiHealth))
    unknown = targets - state - set(HEALTH_FIELDS)
    assert not unknown, f"mapped to no KobukiFeedback field: {sorted(unknown)}"
    unfed = state - targets - STATE_OWN
    assert not unfed, f"KobukiFeedback fields no sub-payload feeds: {sorted(unfed)}"


def a_packet() -> fbm.FeedbackPacket:
    """Every field a distinct value, through the real codec (bytes and back)."""
    packet = fbm.FeedbackPacket(
        basic=fbm.BasicSensors(1001, 1, 2, 4, 40000, 50000, -7, 9, 3, 6, 161, 1),
        docking_ir=fbm.DockingIr(11, 12, 13),
        inertial=fbm.Inertial(9000, -1500),
        cliff_adc=fbm.CliffAdc(1780, 2040, 1680),
        current=fbm.MotorCurrent(21, 34),
        gyro=fbm.RawGyro(77, ((1, 2, 3), (4, 5, 6))),
        gp_input=fbm.GpInput(0x000F, (10, 20, 30, 40)),
    )
    return fbm.decode_feedback(fbm.encode_feedback(packet))


def test_the_state_carries_each_mapped_value() -> None:
    packet = a_packet()
    assert packet.basic is not None
    fb = feedback_from_packet(packet.basic, packet, 12.5)
    assert fb.basic == packet.basic
    assert fb.battery_v == packet.basic.battery_dv / 10.0
    assert fb.heading_rad is not None and math.isclose(fb.heading_rad, math.pi / 2)
    assert fb.angle_rate_radps is not None and math.isclose(fb.angle_rate_radps, math.radians(-15.0))
    assert fb.cliff_adc == (1780, 2040, 1680)
    assert fb.current_a == (0.21, 0.34)
    assert (fb.digital_in, fb.analog_in) == (0x000F, (10, 20, 30, 40))
    assert len(fb.gyro_radps) == 2 and fb.packet == packet


def test_the_probe_prints_every_state_field_but_the_listed_ones() -> None:
    packet = a_packet()
    assert packet.basic is not None
    printed = set(json.loads(feedback_json(feedback_from_packet(packet.basic, packet, 1.0))))
    # the basic block is printed flat, its battery in volts only
    flat = names(fbm.BasicSensors) - {"battery_dv"}
    expected = (names(KobukiFeedback) - set(NOT_PRINTED) - {"basic"}) | flat
    assert {"timestamp_ms", "left_encoder", "right_encoder", "bumper", "wheel_drop", "cliff",
            "charger", "battery_v", "heading_rad", "left_pwm", "right_pwm"} <= printed  # fmt: skip
    assert printed == expected, (
        f"state fields the probe does not print: {sorted(expected - printed)}; "
        f"printed but not state fields: {sorted(printed - expected)}"
    )
