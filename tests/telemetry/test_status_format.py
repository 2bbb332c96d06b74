"""``qbotctl status``'s text: the groups, and the neighbours the daemon hears."""

from __future__ import annotations

from qbotd.cli.qbotctl_format import format_status


def test_status_text_lists_the_neighbours_fresh_and_forgotten() -> None:
    text = format_status(
        {
            "robot": "qbot1",
            "mode": "idle",
            "pose_age": 0.004,
            "loop": {"rate_hz": 100.0},
            "neighbours": {
                "qbot2": {"x_m": 0.45, "y_m": 0.05, "age_s": 0.012, "fresh": True},
                "qbot3": {"x_m": -1.0, "y_m": 0.0, "age_s": 2.5, "fresh": False},
                "qbot4": {"x_m": "?"},
            },
        }
    )
    lines = text.splitlines()
    assert lines[0] == "robot qbot1: mode idle"
    assert "  loop: rate_hz=100.0" in lines
    assert lines[-1] == (
        "  neighbours: qbot2 at (0.450, 0.050) m, 12 ms ago, "
        "qbot3 at (-1.000, 0.000) m, 2500 ms ago, forgotten, qbot4 (malformed)"
    )


def test_status_text_without_neighbours_has_no_such_line() -> None:
    text = format_status({"robot": "qbot", "mode": "idle", "pose_age": None})
    assert "neighbours" not in text and "pose age: none" in text
