"""``python -m gains``."""

from __future__ import annotations

import sys

from gains.cli import main

sys.exit(main())
