"""Command line: ``python -m pyvsrehab figures [--out DIR]`` and
``python -m pyvsrehab atlas --points N [--scheduler ADDR]``."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Dict, Optional, Sequence


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``python -m pyvsrehab``."""
    parser = argparse.ArgumentParser(prog="python -m pyvsrehab", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    fig = sub.add_parser("figures", help="redraw the papers' figures as PNG files")
    fig.add_argument("--out", default="figures", help="output directory (default: ./figures)")
    fig.add_argument("--only", nargs="*", default=None, help="names of figures to draw (default: all)")
    fig.add_argument("--quiet", action="store_true", help="print only the summary")
    at = sub.add_parser("atlas", help="the workspace atlas (certified isotropy over psi) on Dask")
    at.add_argument("--points", type=int, required=True, help="number of task points (a cube grid)")
    at.add_argument("--psi", type=int, default=72, help="psi grid size (default 72)")
    at.add_argument("--scheduler", default=None,
                    help="Dask scheduler address (default: a LocalCluster of --workers workers); "
                         "'local' runs in this process without Dask")
    at.add_argument("--workers", type=int, default=2, help="LocalCluster workers (default 2)")
    at.add_argument("--chunk-seconds", type=float, default=1.0, help="work per Dask task (default 1 s)")
    at.add_argument("--out", default=None, help="write the result to this .npz file")
    args = parser.parse_args(argv)
    if args.command == "figures":
        from .figures import render_all

        paths = render_all(args.out, only=args.only, verbose=not args.quiet)
        print(f"{len(paths)} figures written to {args.out}")
        return 0
    if args.command == "atlas":
        import numpy as np

        from . import atlas

        pts = atlas.grid(args.points)
        t0 = time.perf_counter()
        if args.scheduler == "local":
            r = atlas.compute(pts, psi_count=args.psi)
        else:
            r = atlas.distributed(pts, scheduler=args.scheduler, n_workers=args.workers,
                                  chunk_seconds=args.chunk_seconds, progress=atlas.progress_bar,
                                  psi_count=args.psi)
        dt = time.perf_counter() - t0
        ok = np.asarray(r["status"]) == "ok"
        print(f"atlas: {len(pts)} points x {args.psi} psi in {dt:.1f} s; {int(ok.sum())} with an "
              f"admissible psi; median kappa* {np.median(r['kappa_star'][ok]) if ok.any() else float('nan'):.4g}")
        if args.out:
            arrays: Dict[str, Any] = {k: np.asarray(v) for k, v in r.items()}
            np.savez(args.out, **arrays)
            print(f"atlas: written to {args.out}")
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
