"""``python -m qbotd.bench``: the loop benchmark (qbotd's loop beside a naive sleep loop)."""

from qbotd.bench.loop import main

if __name__ == "__main__":
    raise SystemExit(main())
