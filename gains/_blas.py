"""One BLAS thread for this process, unless its environment already chose.

Imported first by ``gains``, before anything loads numpy or scipy. ``drivers/_blas.py``
does the same for ``drivers`` and gives the reasons and the figures; ``gains`` may not
import ``drivers``, so the line is its own.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
