"""The world simulator: one plant behind the simulated Kobuki firmware and Motive server."""

from __future__ import annotations

from drivers.sim.world import WorldParams, WorldSim

__all__ = ["WorldParams", "WorldSim"]
