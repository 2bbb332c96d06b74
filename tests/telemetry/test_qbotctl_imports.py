"""qbotctl starts light: it loads neither the config's loader nor numpy until a command
needs them (``qbotd.config`` resolves its names on first use)."""

from __future__ import annotations

from pathlib import Path

import qbotd.config as package
from qbotd.config import Config, ConfigError, loader
from tests.lazy_imports import assert_unknown_name_is_an_attribute_error, modules_loaded_by


def test_importing_qbotctl_loads_neither_the_config_loader_nor_numpy() -> None:
    heavy = ("qbotd.config.loader", "numpy", "gains", "rerun")
    assert modules_loaded_by("import qbotd.cli.qbotctl", heavy) == []


def test_the_config_package_still_exports_the_loaders_names() -> None:
    assert package.Config is Config and package.ConfigError is ConfigError
    assert list(package.__all__) == list(loader.__all__)
    assert set(loader.__all__) <= set(dir(package))
    assert_unknown_name_is_an_attribute_error(package)
    first_use = modules_loaded_by("from qbotd.config import load_config", ("qbotd.config.loader",))
    assert first_use == ["qbotd.config.loader"]


def test_each_config_module_imports_first_in_a_fresh_interpreter() -> None:
    # The package resolves its names lazily; a submodule imported first (as the recording
    # test's child imports qbotd.config.outputs) must not pull the loader in half-built.
    folder = Path(package.__file__ or "").parent
    names = sorted(p.stem for p in folder.glob("*.py") if p.stem != "__init__")
    assert "outputs" in names and "loader" in names
    for name in names:
        assert modules_loaded_by(f"import qbotd.config.{name}", ()) == [], name
