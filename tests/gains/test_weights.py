"""LQR weights: validation of shape and definiteness, files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gains import Weights, WeightsError, load_weights


def test_defaults_are_the_thesis_identities() -> None:
    w = Weights()
    np.testing.assert_array_equal(w.q, np.eye(3))
    np.testing.assert_array_equal(w.r, np.eye(2))
    np.testing.assert_array_equal(w.f, np.eye(3))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"q": np.diag([1.0, -1.0, 1.0])}, "Q must be positive semi-definite"),
        ({"f": np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])}, "F must be symmetric"),
        ({"r": np.diag([1.0, 0.0])}, "R must be positive definite"),
        ({"r": np.eye(3)}, "R must be 2x2"),
        ({"q": np.full((3, 3), np.nan)}, "non-finite"),
    ],
    ids=["q-indefinite", "f-asymmetric", "r-singular", "r-shape", "q-nan"],
)
def test_invalid_weights(kwargs: dict[str, np.ndarray], message: str) -> None:
    with pytest.raises(WeightsError, match=message):
        Weights(**kwargs)


def test_semi_definite_q_is_allowed() -> None:
    Weights.from_diagonals(q=(1.0, 1.0, 0.0))


def test_weights_file(tmp_path: Path) -> None:
    path = tmp_path / "w.toml"
    path.write_text("Q = [[2, 0.5, 0], [0.5, 2, 0], [0, 0, 1]]\nR = [[1, 0], [0, 3]]\n")
    w = load_weights(path)
    assert w.q[0, 1] == 0.5 and w.r[1, 1] == 3.0
    np.testing.assert_array_equal(w.f, np.eye(3))
    path.write_text("Q = [[1, 0], [0, 1]]\n")
    with pytest.raises(WeightsError, match="Q must be 3x3"):
        load_weights(path)
    path.write_text("S = 3\n")
    with pytest.raises(WeightsError, match="unknown keys"):
        load_weights(path)
    path.write_text("Q = [[1, 0, 0\n")
    with pytest.raises(WeightsError, match="cannot read"):
        load_weights(path)
