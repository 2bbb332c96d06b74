"""Checks shared by the tests of packages that load their modules on first use."""

from __future__ import annotations

import ast
import subprocess
import sys
from types import ModuleType


def modules_loaded_by(statement: str, modules: tuple[str, ...]) -> list[str]:
    """Which of ``modules`` a fresh interpreter has loaded after running ``statement``."""
    probe = f"import sys; {statement}; print([m for m in {modules!r} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=60, check=True).stdout  # fmt: skip
    loaded = ast.literal_eval(out.strip())
    assert isinstance(loaded, list)
    return [str(m) for m in loaded]


def assert_unknown_name_is_an_attribute_error(package: ModuleType) -> None:
    try:
        getattr(package, "NoSuchThing")  # noqa: B009  (the name is the point)
    except AttributeError as exc:
        assert "NoSuchThing" in str(exc)
    else:
        raise AssertionError("an unknown name resolved")
