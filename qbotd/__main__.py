"""``python -m qbotd``: the same as the ``qbotd`` command."""

from __future__ import annotations

import sys

from qbotd.cli.main import main

sys.exit(main())
