"""The networks in the loop: the per-tick float path against the array path, and what stays
the table's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gains import GainTable, load_table
from gains.nn import NetworkError, NetworkGains, load_network
from gains.nntable import NetworkGainTable, measure_tick_cost

TABLES = Path(__file__).resolve().parents[2] / "gains" / "tables"


@pytest.fixture(scope="module")
def pair() -> tuple[GainTable, NetworkGains]:
    return load_table(TABLES / "circle_r0.5_T9.npz"), load_network(TABLES / "circle_r0.5_T9.nn.npz")


def test_per_tick_floats_equal_the_array_evaluation(pair: tuple[GainTable, NetworkGains]) -> None:
    table, network = pair
    nt = NetworkGainTable(table, network)
    rng = np.random.default_rng(11)
    times = np.concatenate([[0.0, table.duration], rng.uniform(0.0, table.duration, 5000)])
    floats = np.array([nt.gains_at(t) for t in times.tolist()])
    batch = network.evaluate(times).reshape(-1, 6)
    # Same arithmetic in another order: equal to rounding (|K| ~ 1, 84 tanh per call).
    np.testing.assert_allclose(floats, batch, rtol=0, atol=1e-12)
    out = np.empty((2, 3))
    for t in times[:50].tolist():
        assert nt.gain_at(t, out) is out
        np.testing.assert_allclose(out.reshape(6), nt.gains_at(t), rtol=0, atol=1e-12)
    for bad in (-1e-9, table.duration + 1e-6, float("nan")):
        with pytest.raises(ValueError, match="outside"):
            nt.gains_at(bad)
    with pytest.raises(ValueError, match="shape"):
        nt.gain_at(1.0, np.empty(6))


def test_everything_but_k_stays_the_tables(pair: tuple[GainTable, NetworkGains]) -> None:
    table, network = pair
    nt = NetworkGainTable(table, network)
    assert isinstance(nt, GainTable) and nt.network is network
    assert nt.duration == table.duration and nt.dt_s == table.dt_s and nt.meta is table.meta
    assert nt.gains is table.gains and nt.reference is table.reference
    for t in (0.0, 3.3, 26.9):
        assert nt.nominal_floats_at(t) == table.nominal_floats_at(t)
    # K differs from the table's, by less than 1 % of each entry's range.
    times = np.linspace(0.0, table.duration, 200).tolist()
    diff = np.array([nt.gains_at(t) for t in times]) - np.array([table.gains_at(t) for t in times])
    assert np.abs(diff).max() > 0.0
    assert (np.abs(diff).max(axis=0) < 0.01 * network.scale).all()


def test_networks_of_another_table_are_refused(pair: tuple[GainTable, NetworkGains]) -> None:
    _, network = pair
    with pytest.raises(NetworkError, match="another table"):
        NetworkGainTable(load_table(TABLES / "circle_r0.2_T3.6.npz"), network)


def test_tick_cost_measures_all_three_in_one_run(pair: tuple[GainTable, NetworkGains]) -> None:
    cost = measure_tick_cost(*pair, calls=500, cold_calls=3)
    assert cost.calls == 500
    for value in (cost.table_us, cost.network_us, cost.network_numpy_us):
        assert 0.0 < value < 10_000.0
    for cold in (cost.table_cold_us, cost.network_cold_us, cost.network_numpy_cold_us):
        assert cold is not None and 0.0 < cold < 100_000.0
    assert measure_tick_cost(*pair, calls=10).table_cold_us is None


@pytest.mark.parametrize(
    "name", sorted(p.name.removesuffix(".npz") for p in TABLES.glob("*.npz") if ".nn." not in p.name)
)
def test_every_shipped_table_has_its_networks_within_the_goal(name: str) -> None:
    """builtin:NAME with [gains] source = "network" finds gains/tables/NAME.nn.npz."""
    from gains.compare import compare

    table, network = load_table(TABLES / f"{name}.npz"), load_network(TABLES / f"{name}.nn.npz")
    network.check_matches(table)
    assert network.meta["command"].startswith(f"python -m gains fit-nn gains/tables/{name}.npz")
    result = compare(table, network, samples=500, seed=2)
    assert result.network_ok
