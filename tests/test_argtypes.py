"""gains' argument types (gains/argtypes.py) against the drivers' (drivers/cliargs.py).

gains may not import drivers, so it keeps its own copy; this test holds the copy to the
original: the same names, and on a table of valid and invalid inputs the same value or
the same one-line error.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import pytest

from drivers import cliargs
from gains import argtypes

# Names only the drivers' module has, and why gains does without them.
DRIVERS_ONLY = {
    "POSE_FLAGS": "gains has no pose flag",
    "pose": "a Pose2D (drivers.hal); gains parses triples with float_list(3)",
    "pose_argv": "gains has no pose flag",
    "port": "gains opens no sockets",
}

# The types by name (a factory called with its arguments), and the words each is given.
NUMBERS = ["1", "0.5", "-0.5", "-1e-3", "0", "-0", "1e3", "2", "nan", "inf", "-inf", "x", "", " 3 "]
TYPES: dict[str, tuple[tuple[Any, ...] | None, list[str]]] = {
    "finite": (None, NUMBERS),
    "positive": (None, NUMBERS),
    "non_negative": (None, NUMBERS),
    "probability": (None, [*NUMBERS, "1.0", "1.0001"]),
    "fraction": (None, [*NUMBERS, "0.999", "1"]),
    "bounded": ((-0.5, 0.1, "s"), [*NUMBERS, "0.1", "0.1001", "-0.5001"]),
    "int_at_least": ((1,), ["1", "0", "-1", "7", "1.5", "nan", "x", "", "-3"]),
    "float_list": (
        (3,),
        [
            "0.4,0,1.5708",
            "-0.5,0,1",
            "-0.5,-0.25,-3.1",
            "1,2",
            "1,2,3,4",
            "1,,2,3",
            "1,2,nan",
            "1,x,3",
            "",
            "1e-3,-2e2,0",
        ],
    ),
}


def outcome(parse: Callable[[str], object], text: str) -> tuple[str, object]:
    try:
        return "value", parse(text)
    except argparse.ArgumentTypeError as exc:
        return "error", str(exc)


def test_gains_has_the_drivers_names_and_no_others() -> None:
    shared = set(cliargs.__all__) - set(DRIVERS_ONLY)
    assert set(argtypes.__all__) == shared, (
        f"only in gains: {sorted(set(argtypes.__all__) - shared)}, "
        f"only in drivers: {sorted(shared - set(argtypes.__all__))}"
    )
    assert set(TYPES) == shared, f"types without a row here: {sorted(shared - set(TYPES))}"


@pytest.mark.parametrize("name", sorted(TYPES))
def test_gains_copy_behaves_as_the_drivers(name: str) -> None:
    factory_args, words = TYPES[name]
    ours, theirs = getattr(argtypes, name), getattr(cliargs, name)
    if factory_args is not None:
        ours, theirs = ours(*factory_args), theirs(*factory_args)
    kinds = set()
    for text in words:
        got = outcome(ours, text)
        assert got == outcome(theirs, text), f"{name}({text!r})"
        kinds.add(got[0])
    assert kinds == {"value", "error"}, f"{name}: the table has to try both kinds"


def test_pose_and_a_triple_agree() -> None:
    triple = cliargs.float_list(3)
    for text in ("0.4,0,1.5708", "-0.5,0,1", "-0.5,-0.25,-3.1"):
        p = cliargs.pose(text)
        assert [p.x_m, p.y_m, p.theta_rad] == triple(text) == argtypes.float_list(3)(text)
    for text in ("1,2", "1,2,nan", "1,x,3", "1,2,3,4"):
        with pytest.raises(argparse.ArgumentTypeError):
            cliargs.pose(text)
        with pytest.raises(argparse.ArgumentTypeError):
            argtypes.float_list(3)(text)


def test_a_negative_triple_after_its_flag_parses() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--x0", type=cliargs.pose)
    for argv in (["--x0", "-0.5,0,1"], ["--x0=-0.5,0,1"]):
        pose = parser.parse_args(cliargs.pose_argv(argv)).x0
        assert (pose.x_m, pose.y_m, pose.theta_rad) == (-0.5, 0.0, 1.0)
