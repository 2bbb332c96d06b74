"""The package's names load their modules on first use: each resolves to its home module's
object, the type checker's imports name the same homes, and the standby pacer's process
does not load the driver or the firmware."""

from __future__ import annotations

import ast
from pathlib import Path

import drivers.kobuki as package
from tests.lazy_imports import assert_unknown_name_is_an_attribute_error, modules_loaded_by


def test_every_name_resolves_to_its_home_modules_object() -> None:
    import importlib

    homes = package._HOMES
    assert set(homes) == set(package.__all__)
    for name, home in homes.items():
        module = importlib.import_module(f"drivers.kobuki.{home}")
        assert getattr(package, name) is getattr(module, name), name


def test_the_type_checkers_imports_name_the_same_homes() -> None:
    tree = ast.parse(Path(package.__file__ or "").read_text())
    guarded = next(n for n in tree.body if isinstance(n, ast.If))
    seen = {
        alias.name: (node.module or "").removeprefix("drivers.kobuki.")
        for node in guarded.body if isinstance(node, ast.ImportFrom)
        for alias in node.names
    }  # fmt: skip
    assert seen == package._HOMES


def test_an_unknown_name_is_an_attribute_error() -> None:
    assert_unknown_name_is_an_attribute_error(package)


def test_the_standby_pacer_loads_neither_the_driver_nor_the_firmware() -> None:
    heavy = ("drivers.kobuki.driver", "drivers.kobuki.firmware", "numpy")
    assert modules_loaded_by("import drivers.kobuki.pacer", heavy) == []
