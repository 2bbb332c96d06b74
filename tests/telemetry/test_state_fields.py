"""TickRecord (qbotd/runtime/records.py) against what telemetry sends and decodes of it.

The state message's keys (qbotd/telemetry/schema.py ``STATE_KEYS``, written by both
``encode_tick`` and the fast ``stateenc.encode_state``) and ``StateSample``'s fields: a
field added to TickRecord and not to these fails here, naming it.
"""

from __future__ import annotations

import dataclasses

import msgpack

from qbotd.runtime.records import TickRecord
from qbotd.telemetry.schema import STATE_KEYS, StateSample, decode_state, encode_tick
from qbotd.telemetry.stateenc import encode_state

# TickRecord fields StateSample leaves in the message (subscribers read them from the map).
NOT_DECODED = {"gains", "pose_age_s", "lateness_s", "compute_s", "pose_measured"}


def a_tick() -> TickRecord:
    return TickRecord(
        seq=300, t_s=1.5, stamp_s=1000.25, pose=(0.1, 0.2, 0.3), nominal=(0.4, 0.5, 0.6),
        error=(-0.3, -0.3, -0.3), u=(0.2, -0.7), mode="running",
        gains=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0), pose_age_s=0.004, lateness_s=0.0002,
        compute_s=0.0003, pose_measured=(0.11, 0.21, 0.31),
    )  # fmt: skip


def fields(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def test_every_tick_field_has_its_state_key() -> None:
    tick = fields(TickRecord)
    assert list(STATE_KEYS) == tick, (
        f"TickRecord fields with no state key: {sorted(set(tick) - set(STATE_KEYS))}; "
        f"state keys of no TickRecord field: {sorted(set(STATE_KEYS) - set(tick))}"
    )


def test_both_encoders_write_the_keys_and_values_of_the_tick() -> None:
    rec = a_tick()
    for encode in (encode_tick, encode_state):
        msg = msgpack.unpackb(encode(rec), raw=False)
        assert list(msg) == list(STATE_KEYS.values()), encode.__name__
        for name, key in STATE_KEYS.items():
            value = getattr(rec, name)
            assert msg[key] == (list(value) if isinstance(value, tuple) else value), key


def test_state_sample_takes_the_tick_fields_of_its_names() -> None:
    sample, tick = fields(StateSample), fields(TickRecord)
    assert set(sample) <= set(tick), f"not TickRecord fields: {sorted(set(sample) - set(tick))}"
    missing = set(tick) - set(sample) - NOT_DECODED
    assert not missing, f"TickRecord fields StateSample neither decodes nor lists: {sorted(missing)}"
    types = {f.name: f.type for f in dataclasses.fields(TickRecord)}
    assert all(f.type == types[f.name] for f in dataclasses.fields(StateSample))
    rec, decoded = a_tick(), decode_state(encode_tick(a_tick()))
    assert all(getattr(decoded, name) == getattr(rec, name) for name in sample)
