"""``python -m qbotd.recording {verify,repair} FILE...``: check or repair .rrd recordings."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from qbotd.recording.errors import RepairError
from qbotd.recording.repair import repair_incomplete, repair_rrd, verify_rrd


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m qbotd.recording",
        description="Check or repair qbotd recordings (.rrd). A recording of a run that was "
        "killed has no footer; 'repair' rewrites what is decodable so 'rerun rrd verify' "
        "accepts it (the original is kept as FILE.truncated).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    verify = sub.add_parser("verify", help="run 'rerun rrd verify' on each FILE")
    verify.add_argument("files", nargs="+", type=Path, metavar="FILE")
    repair = sub.add_parser("repair", help="repair FILE in place, or every footer-less .rrd in DIR")
    repair.add_argument("files", nargs="+", type=Path, metavar="FILE|DIR")
    repair.add_argument("--out", type=Path, help="write the repaired copy here (one FILE only)")
    args = parser.parse_args(argv)

    if args.command == "verify":
        status = 0
        for path in args.files:
            ok, message = verify_rrd(path)
            print(f"{path}: {'ok' if ok else 'FAILED'}" + ("" if ok else f"\n{message}"))
            status |= 0 if ok else 1
        return status
    if args.out is not None and len(args.files) != 1:
        parser.error("--out takes exactly one FILE")
    status = 0
    for path in args.files:
        try:
            if path.is_dir():
                for fixed in repair_incomplete(path):
                    print(f"repaired {fixed}")
            else:
                print(f"repaired {repair_rrd(path, out=args.out)}")
        except RepairError as exc:
            print(f"error: {exc}", file=sys.stderr)
            status = 1
    return status


if __name__ == "__main__":
    raise SystemExit(main())
