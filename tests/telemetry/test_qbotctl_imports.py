"""qbotctl starts light: it loads neither the config's loader nor numpy until a command
needs them (``qbotd.config`` resolves its names on first use)."""

from __future__ import annotations

import subprocess
import sys

from qbotd.config import Config, ConfigError


def _loaded(statement: str, modules: tuple[str, ...]) -> list[str]:
    probe = f"import sys; {statement}; print([m for m in {modules!r} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=60, check=True).stdout  # fmt: skip
    return list(eval(out))  # noqa: S307  (our own probe's printed list)


def test_importing_qbotctl_loads_neither_the_config_loader_nor_numpy() -> None:
    heavy = ("qbotd.config.loader", "numpy", "gains", "rerun")
    assert _loaded("import qbotd.cli.qbotctl", heavy) == []


def test_the_config_package_still_exports_the_loaders_names() -> None:
    import qbotd.config as package
    from qbotd.config import loader

    assert package.Config is Config and package.ConfigError is ConfigError
    assert list(package.__all__) == list(loader.__all__)
    assert set(loader.__all__) <= set(dir(package))
    try:
        package.NoSuchName  # noqa: B018
    except AttributeError as exc:
        assert "NoSuchName" in str(exc)
    else:
        raise AssertionError("an unknown name resolved")
    assert _loaded("from qbotd.config import load_config", ("qbotd.config.loader",)) == [
        "qbotd.config.loader"
    ]
