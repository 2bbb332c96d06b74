"""Offline gain toolchain: references, Riccati gain tables, controllability, network fit."""

from __future__ import annotations

__all__: list[str] = []
