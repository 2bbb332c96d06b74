"""One BLAS thread for this process, unless its environment already chose.

Imported first by the package, before anything loads numpy: OpenBLAS reads
``OPENBLAS_NUM_THREADS`` once, when numpy (or scipy) loads it. The project's linear algebra
is 3x3 matrices and 6-vectors, where a BLAS thread pool only costs: it is started at import,
0.12 s of CPU for each process on the 2-core VM (``qbotd simulate --help``, six alternating
pairs: 0.73-0.80 s against 0.60-0.67 s). A value the user set is kept.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
