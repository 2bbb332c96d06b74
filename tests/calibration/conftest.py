"""The system tests' process fixture, for the calibration tests that run qbotd processes."""

from __future__ import annotations

from tests.system.conftest import spawn

__all__ = ["spawn"]
