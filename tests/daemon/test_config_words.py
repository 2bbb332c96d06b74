"""Config fields that take one of a few words (qbotd/config/words.py): each is typed by its
``Literal`` and loads only its words, a wrong one failing with the key and every word."""

from __future__ import annotations

from typing import Any

import pytest

from qbotd.config import (
    ConfigError,
    GainsSection,
    RunSection,
    StartGateSection,
    TelemetrySection,
    parse_config,
)
from qbotd.config import words as w

# (section, key, its class, the Literal's name in qbotd.config.words)
FIELDS: list[tuple[str, str, type, str]] = [
    ("telemetry", "state_publish", TelemetrySection, "StatePublish"),
    ("run", "start_on", RunSection, "StartOn"),
    ("start_gate", "kind", StartGateSection, "GateKind"),
    ("start_gate", "region_lookup", StartGateSection, "RegionLookup"),
    ("gains", "source", GainsSection, "GainsSource"),
]
IDS = [f"{section}.{key}" for section, key, _, _ in FIELDS]


def words(literal_name: str) -> tuple[str, ...]:
    literal: Any = getattr(w, literal_name)
    return w.words_of(literal)


@pytest.mark.parametrize(("section", "key", "cls", "literal"), FIELDS, ids=IDS)
def test_a_wrong_word_names_the_key_and_the_words(
    section: str, key: str, cls: type, literal: str
) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config({section: {key: "sometimes"}})
    allowed = words(literal)
    listed = ", ".join(repr(x) for x in allowed[:-1]) + f" or {allowed[-1]!r}"
    assert str(info.value) == f"{section}.{key}: must be {listed}, got 'sometimes'"


@pytest.mark.parametrize(("section", "key", "cls", "literal"), FIELDS, ids=IDS)
def test_every_word_loads_and_the_field_is_typed_by_its_literal(
    section: str, key: str, cls: type, literal: str
) -> None:
    assert cls.__annotations__[key] == literal  # the type checker sees the Literal
    assert getattr(cls(), key) in words(literal)  # the default is a word
    for word in words(literal):
        if (section, key, word) == ("start_gate", "kind", "region"):
            continue  # needs a region file: tests/daemon/test_basin_gate.py
        config = parse_config({section: {key: word}})
        assert getattr(getattr(config, section), key) == word


@pytest.mark.parametrize(("section", "key", "cls", "literal"), FIELDS, ids=IDS)
def test_a_word_of_another_type_is_refused(section: str, key: str, cls: type, literal: str) -> None:
    with pytest.raises(ConfigError, match=rf"^{section}\.{key}: must be str, got 3$"):
        parse_config({section: {key: 3}})
