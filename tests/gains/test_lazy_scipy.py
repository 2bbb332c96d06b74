"""Loading tables never imports scipy: it costs ~0.4 s, paid by every ``qbotd`` and
``qbotctl`` process (and each of the suite's CLI tests) that never builds a table."""

from __future__ import annotations

import subprocess
import sys

PROGRAMS = ("qbotd.cli.main", "qbotd.cli.qbotctl", "qbotd.runtime.service", "gains")


def test_the_programs_and_the_daemon_import_without_scipy() -> None:
    code = (
        "import importlib, sys\n"
        f"for name in {PROGRAMS!r}: importlib.import_module(name)\n"
        "import gains\n"
        "gains.load_table(gains.__path__[0] + '/tables/circle_r0.5_T9.npz')\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert out.stdout.strip() == "[]", out.stdout
