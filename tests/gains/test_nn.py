"""The gain networks: shipped file within 1 % of range, Jacobian, reproducible fit, bad files."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from gains import Circle, GainsError, GainTable, build_table, load_table
from gains.nn import (
    N_PARAMS,
    RANGE_FLOOR_FRACTION,
    NetworkError,
    NetworkGains,
    entry_scales,
    forward,
    jacobian,
    load_network,
    save_network,
)
from gains.nnfit import FitOptions, FitProgress, fit_entry
from gains.riccati import dense_gain

TABLES = Path(__file__).resolve().parents[2] / "gains" / "tables"
SHIPPED_TABLE = TABLES / "circle_r0.5_T9.npz"
SHIPPED_NETWORK = TABLES / "circle_r0.5_T9.nn.npz"


@pytest.fixture(scope="module")
def shipped() -> tuple[GainTable, NetworkGains]:
    return load_table(SHIPPED_TABLE), load_network(SHIPPED_NETWORK)


def test_shipped_networks_within_one_percent_of_each_range(
    shipped: tuple[GainTable, NetworkGains],
) -> None:
    table, network = shipped
    network.check_matches(table)
    rng = np.random.default_rng(20260101)
    times = np.sort(rng.uniform(0.0, table.duration, 10_000))
    truth = dense_gain(table.reference, table.weights, duration_s=table.duration)(times)
    error = np.abs(network.evaluate(times) - truth).reshape(-1, 6).max(axis=0)
    scales = entry_scales(table.gains)
    assert (scales.scale == scales.range).all(), "no floor is active on the default table"
    assert (error <= 0.01 * scales.range).all(), error / scales.range


def test_shipped_network_records_how_it_was_made(shipped: tuple[GainTable, NetworkGains]) -> None:
    _, network = shipped
    assert network.meta["command"].startswith(
        "python -m gains fit-nn gains/tables/circle_r0.5_T9.npz"
    )
    assert network.meta["training"]["seed"] == 0
    assert network.meta["layers"] == [1, 7, 7, 1]
    assert len(network.meta["training"]["entries"]) == 6


def test_gain_at_agrees_with_batch_evaluation(shipped: tuple[GainTable, NetworkGains]) -> None:
    _, network = shipped
    times = np.linspace(0.0, network.duration, 101)
    out = np.empty((2, 3))
    batch = network.evaluate(times)
    for t, expected in zip(times.tolist(), batch, strict=True):
        np.testing.assert_allclose(network.gain_at(t), expected, rtol=0, atol=1e-13)
        assert network.gain_at(t, out) is out
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-13)
    strided = np.zeros((2, 6))
    network.gain_at(1.5, strided[:, ::2])
    np.testing.assert_allclose(
        strided[:, ::2], network.evaluate(np.array([1.5]))[0], rtol=0, atol=1e-13
    )
    for bad in (-1e-9, network.duration + 1e-6, float("nan")):
        with pytest.raises(ValueError, match="outside"):
            network.gain_at(bad)
    with pytest.raises(ValueError):
        network.evaluate(np.array([0.0, -1.0]))


def test_analytic_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(7)
    params = rng.normal(0.0, 1.0, N_PARAMS)
    x = np.linspace(-1.0, 1.0, 13)
    jac = jacobian(params, x)
    step = 1e-6
    numeric = np.empty_like(jac)
    for j in range(N_PARAMS):
        dp = np.zeros(N_PARAMS)
        dp[j] = step
        numeric[:, j] = (forward(params + dp, x) - forward(params - dp, x)) / (2 * step)
    np.testing.assert_allclose(jac, numeric, rtol=0, atol=1e-8)


def test_fit_is_reproducible_bit_for_bit(default_table: GainTable) -> None:
    options = FitOptions(seed=5, epochs=15, max_restarts=2, stride=10, target_fraction=1e-9)
    seen: list[FitProgress] = []
    first = fit_entry(default_table, 3, options, progress=seen.append)
    second = fit_entry(default_table, 3, options)
    assert first.params.tobytes() == second.params.tobytes()
    assert first.max_fraction == second.max_fraction
    assert [p.restart for p in seen] == [1, 2] and seen[-1].done and seen[0].entry == "K21"
    other = fit_entry(default_table, 3, FitOptions(seed=6, epochs=15, max_restarts=1, stride=10))
    assert other.params.tobytes() != first.params.tobytes()


def test_fit_options_are_validated(default_table: GainTable) -> None:
    for bad in (
        {"seed": -1},
        {"epochs": 0},
        {"method": "sgd"},
        {"max_restarts": 0},
        {"target_fraction": float("nan")},
        {"stride": -1},
    ):
        with pytest.raises(GainsError):
            FitOptions(**bad)
    with pytest.raises(GainsError, match="0..5"):
        fit_entry(default_table, 6)


def test_near_constant_entry_gets_the_documented_floor() -> None:
    gains = np.zeros((5, 2, 3))
    gains[:, 0, 0] = np.linspace(-2.0, 2.0, 5)
    gains[:, 1, 2] = 0.7  # constant
    scales = entry_scales(gains)
    assert scales.range[5] == 0.0
    assert scales.scale[5] == pytest.approx(RANGE_FLOOR_FRACTION * 2.0)
    assert scales.scale[0] == 4.0 and scales.center[5] == 0.7
    assert (entry_scales(np.zeros((3, 2, 3))).scale == 1.0).all()


def test_save_load_round_trip(tmp_path: Path, shipped: tuple[GainTable, NetworkGains]) -> None:
    _, network = shipped
    path = tmp_path / "sub" / "n.nn.npz"
    save_network(network, path)
    again = load_network(path)
    assert again.params.tobytes() == network.params.tobytes()
    assert again.gain_at(1.234).tobytes() == network.gain_at(1.234).tobytes()
    assert again.meta["training"] == network.meta["training"]


def test_networks_of_another_table_are_refused(shipped: tuple[GainTable, NetworkGains]) -> None:
    _, network = shipped
    other = build_table(Circle(0.5, 9.0), duration_s=18.0, dt_s=0.01)
    with pytest.raises(NetworkError, match="another table"):
        network.check_matches(other)


def rewrite(src: Path, dst: Path, **changes: object) -> None:
    with np.load(src, allow_pickle=False) as npz:
        contents = {name: npz[name] for name in npz.files}
    meta = json.loads(str(contents["meta"][()]))
    meta.update(changes)
    contents["meta"] = np.array(json.dumps(meta, sort_keys=True))
    np.savez(dst, **contents)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"version": 2}, "version 2 is not supported"),
        ({"format": "other"}, "format is 'other'"),
        ({"layers": [1, 5, 1]}, "layers"),
    ],
    ids=["version", "format", "layers"],
)
def test_wrong_version_or_format_is_refused(
    tmp_path: Path, changes: dict[str, object], message: str
) -> None:
    path = tmp_path / "n.npz"
    rewrite(SHIPPED_NETWORK, path, **changes)
    with pytest.raises(NetworkError, match=message):
        load_network(path)


def test_edited_contents_fail_the_checksum(tmp_path: Path) -> None:
    path = tmp_path / "n.npz"
    rewrite(SHIPPED_NETWORK, path, command="edited")
    with pytest.raises(NetworkError, match="checksum"):
        load_network(path)


def test_missing_garbage_truncated_and_table_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(NetworkError, match="no such"):
        load_network(tmp_path / "absent.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"\x00not a zip at all" * 10)
    with pytest.raises(NetworkError, match="not a readable"):
        load_network(garbage)
    data = SHIPPED_NETWORK.read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(NetworkError):
        load_network(truncated)
    with pytest.raises(NetworkError, match="missing"):
        load_network(SHIPPED_TABLE)


def test_random_corruption_never_yields_networks(tmp_path: Path) -> None:
    data = bytearray(SHIPPED_NETWORK.read_bytes())
    with zipfile.ZipFile(SHIPPED_NETWORK) as zf:
        offsets = [info.header_offset for info in zf.infolist()]
    rng = np.random.default_rng(1234)
    path = tmp_path / "n.npz"
    shipped = load_network(SHIPPED_NETWORK).params.tobytes()
    for trial in range(200):
        corrupt = bytearray(data)
        if trial % 4 == 0:
            start = int(rng.integers(0, len(data)))
            corrupt[start : start + 8] = rng.integers(0, 256, 8, dtype=np.uint8).tobytes()
        elif trial % 4 == 1:
            corrupt[int(rng.integers(0, len(data)))] ^= 1 << int(rng.integers(0, 8))
        elif trial % 4 == 2:
            corrupt[offsets[int(rng.integers(0, len(offsets)))] + int(rng.integers(0, 40))] ^= 0xFF
        else:
            corrupt = corrupt[: int(rng.integers(0, len(data)))]
        path.write_bytes(bytes(corrupt))
        try:
            network = load_network(path)
        except NetworkError:
            continue
        # A flip the format cannot see (zip padding, say) must leave the networks intact.
        assert network.params.tobytes() == shipped
