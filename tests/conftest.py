"""Suite-wide set-up: compiled modules are cached, for pytest and for the processes it starts.

The suite starts about 400 Python processes (daemons, world simulators, pacers, CLIs). A
host that sets PYTHONDONTWRITEBYTECODE (some CI images do) makes each of them compile every
project module it imports again: 0.2 s of CPU more for each ``qbotd`` process (0.82 against
0.61 s, five runs each of ``qbotd simulate --help`` on the 2-core VM), and pytest rewrites
every test module's asserts again at each collection (9 of its 11 s). The cache is written
next to the sources (``__pycache__/``, ignored by git); nothing else changes.
"""

from __future__ import annotations

import os
import sys

sys.dont_write_bytecode = False  # this process: pytest's rewritten test modules, the imports
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)  # every process the tests start
