"""The simulated Kobuki as a process (``python -m drivers.kobuki.mock``) and its line commands."""

from __future__ import annotations

from drivers.kobuki.mock.control import COMMAND_HELP, ControlError, apply_line

__all__ = ["COMMAND_HELP", "ControlError", "apply_line"]
