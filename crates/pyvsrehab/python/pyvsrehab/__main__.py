"""Command line: ``python -m pyvsrehab figures [--out DIR]``."""

from __future__ import annotations

import argparse
import sys
from typing import Optional, Sequence


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``python -m pyvsrehab``."""
    parser = argparse.ArgumentParser(prog="python -m pyvsrehab", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    fig = sub.add_parser("figures", help="redraw the papers' figures as PNG files")
    fig.add_argument("--out", default="figures", help="output directory (default: ./figures)")
    fig.add_argument("--only", nargs="*", default=None, help="names of figures to draw (default: all)")
    fig.add_argument("--quiet", action="store_true", help="print only the summary")
    args = parser.parse_args(argv)
    if args.command == "figures":
        from .figures import render_all

        paths = render_all(args.out, only=args.only, verbose=not args.quiet)
        print(f"{len(paths)} figures written to {args.out}")
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
