"""House rules of the repository, checked mechanically."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```sh\n(.*?)```", text, re.S)
    assert block, "README.md must open with a ```sh block of the two commands"
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_readme_opens_with_two_commands() -> None:
    text = (ROOT / "README.md").read_text()
    assert text.index("```sh") < 40, "the two commands must be the README's first lines"
    assert len(readme_commands()) == 2


def test_ci_runs_the_readme_test_command() -> None:
    ci = (ROOT / ".ci" / "run").read_text()
    assert readme_commands()[1] in ci.splitlines()


def test_timing_tests_run_after_the_parallel_run_and_alone_ones_last() -> None:
    """Tests marked timing depend on wall-clock timing: beside the parallel workers they
    fail at random on a 2-core machine, so the test command runs them afterwards. They idle
    most of the time (0.6 of a core on average), so two run at once; the ones marked alone
    (a tight bound, or load of their own) run last, one at a time."""
    steps = [step.strip() for step in readme_commands()[1].split("&&")]
    pytest_steps = [step for step in steps if " -m pytest" in step]
    assert pytest_steps == [
        '.venv/bin/python -m pytest -n 3 --dist worksteal -m "not timing"',
        '.venv/bin/python -m pytest -n 2 --dist worksteal -m "timing and not alone"',
        ".venv/bin/python -m pytest -m alone",
    ]


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_layering() -> None:
    forbidden = {"drivers": {"qbotd", "gains"}, "gains": {"qbotd", "drivers"}}
    for package, banned in forbidden.items():
        for path in (ROOT / package).rglob("*.py"):
            bad = imports_of(path) & banned
            assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"


def qbotd_subpackages_imported_by(path: Path) -> set[str]:
    """The qbotd subpackages a module imports (``qbotd.control.safety`` -> ``control``)."""
    tree = ast.parse(path.read_text())
    names: set[str] = set()
    for node in ast.walk(tree):
        modules: list[str] = []
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            modules = [node.module]
        names.update(m.split(".")[1] for m in modules if m.startswith("qbotd.") and "." in m)
    return names


# Inside qbotd/, lower layers never import higher ones (ARCHITECTURE.md section 1):
# the law and the config know nothing of the running daemon; the runtime knows nothing of
# the programs that drive it; nothing but the command-line programs imports them.
_PROGRAMS = {"cli", "bench"}
_JOBS = {"sim", "analysis", "basin"}
_OUTPUTS = {"recording", "telemetry"}
QBOTD_FORBIDDEN = {
    "control": _PROGRAMS | _JOBS | _OUTPUTS | {"runtime", "calibration"},
    "config": _PROGRAMS | _JOBS | {"runtime", "recording", "calibration"},
    "calibration": _PROGRAMS | _JOBS | _OUTPUTS,
    "runtime": _PROGRAMS | _JOBS,
    "recording": _PROGRAMS | _JOBS,
    "telemetry": _PROGRAMS | _JOBS | {"recording"},
    "sim": _PROGRAMS | {"basin"},
    "analysis": _PROGRAMS | {"basin"},
    "basin": _PROGRAMS,
    "bench": {"cli"},
}


def test_qbotd_subpackages_are_layered() -> None:
    assert set(QBOTD_FORBIDDEN) | _PROGRAMS >= {
        p.name for p in (ROOT / "qbotd").iterdir() if (p / "__init__.py").exists()
    }, "a new qbotd subpackage needs its place in QBOTD_FORBIDDEN"
    bad = []
    for package, banned in QBOTD_FORBIDDEN.items():
        for path in (ROOT / "qbotd" / package).rglob("*.py"):
            for name in sorted(qbotd_subpackages_imported_by(path) & banned):
                bad.append(f"{path.relative_to(ROOT)} imports qbotd.{name}")
    assert not bad, "\n".join(bad)


def test_qbotd_top_level_holds_only_the_package_entry() -> None:
    flat = sorted(p.name for p in (ROOT / "qbotd").glob("*.py"))
    assert flat == ["__init__.py", "__main__.py"], flat


MAX_MODULE_LINES = 300


def test_no_module_is_over_300_lines() -> None:
    """Small modules with one idea each: a module past the limit is split instead."""
    offenders = sorted(
        f"{path.relative_to(ROOT).as_posix()} ({lines} lines)"
        for package in ("qbotd", "drivers", "gains", "tests")
        for path in (ROOT / package).rglob("*.py")
        if (lines := len(path.read_text().splitlines())) > MAX_MODULE_LINES
    )
    assert not offenders, f"modules over {MAX_MODULE_LINES} lines: {', '.join(offenders)}"
