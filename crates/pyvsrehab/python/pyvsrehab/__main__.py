"""Command line: ``python -m pyvsrehab figures [--out DIR]``,
``python -m pyvsrehab atlas --points N [--tangents T --mode M] [--scheduler ADDR]`` and
``python -m pyvsrehab design-sweep [--l-b ...] [--phi ...] [--scheduler ADDR]``."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Dict, Optional, Sequence


def _dask_options(p: argparse.ArgumentParser) -> None:
    """The options every Dask-distributed subcommand takes."""
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address (default: a LocalCluster of --workers workers); "
                        "'local' runs in this process without Dask")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster workers (default 2)")
    p.add_argument("--chunk-seconds", type=float, default=1.0, help="work per Dask task (default 1 s)")
    p.add_argument("--out", default=None, help="write the result to this .npz file")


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
    _dask_options(at)
    at.add_argument("--tangents", type=int, default=None,
                    help="T path tangents over the hemisphere: the mode atlas per point x tangent")
    at.add_argument("--mode", default="assistive",
                    help="mode of the tangent atlas: assistive, resistive, corrective, passive")
    ds = sub.add_parser("design-sweep", help="the belt-idler VSM design sweep (PRBM vs exact elastica) on Dask")
    ds.add_argument("--l-b", type=float, nargs="+", default=[1.0, 2.0, 3.0, 4.0, 5.0], help="beam lengths L_b [m]")
    ds.add_argument("--phi", type=float, nargs="+", default=[0.1, 0.4, 0.8, 1.2, 1.5], help="beam angles phi [rad]")
    ds.add_argument("--ei", type=float, nargs="+", default=[3.0], help="flexural rigidities EI [N m^2]")
    ds.add_argument("--radius", type=float, nargs="+", default=[1.0], help="pulley radii r [m]")
    ds.add_argument("--dl-range", type=float, nargs="+", default=[-5.0, 7.0],
                    help="carriage windows as pairs: DL_MIN DL_MAX [DL_MIN DL_MAX ...] [m]")
    ds.add_argument("--c", type=float, default=10.0, help="pulley half spacing c [m] (default 10)")
    ds.add_argument("--dl-samples", type=int, default=13, help="carriage positions per window (default 13)")
    ds.add_argument("--no-prbm-error", action="store_true", help="skip the exact elastica (no PRBM error)")
    _dask_options(ds)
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
        kw: Dict[str, Any] = {"psi_count": args.psi}
        if args.tangents is not None:
            kw.update(tangents=atlas.hemisphere(args.tangents), mode=args.mode)
        t0 = time.perf_counter()
        if args.scheduler == "local":
            r = atlas.compute(pts, **kw)
        else:
            r = atlas.distributed(pts, scheduler=args.scheduler, n_workers=args.workers,
                                  chunk_seconds=args.chunk_seconds, progress=atlas.progress_bar, **kw)
        dt = time.perf_counter() - t0
        ok = np.asarray(r["status"]) == "ok"
        if args.tangents is not None:
            med = np.median(r["ratio_star"][ok]) if ok.any() else float("nan")
            print(f"atlas: {len(pts)} points x {args.tangents} tangents x {args.psi} psi ({args.mode}) in "
                  f"{dt:.1f} s; {int(ok.sum())} with an admissible psi; median ratio* {med:.4g}")
        else:
            print(f"atlas: {len(pts)} points x {args.psi} psi in {dt:.1f} s; {int(ok.sum())} with an "
                  f"admissible psi; median kappa* {np.median(r['kappa_star'][ok]) if ok.any() else float('nan'):.4g}")
        if args.out:
            arrays: Dict[str, Any] = {k: np.asarray(v) for k, v in r.items()}
            np.savez(args.out, **arrays)
            print(f"atlas: written to {args.out}")
        return 0
    if args.command == "design-sweep":
        import functools

        import numpy as np

        from . import atlas

        if len(args.dl_range) % 2:
            parser.error("--dl-range takes pairs DL_MIN DL_MAX")
        grid_kw: Dict[str, Any] = dict(l_b=args.l_b, phi=args.phi, ei=args.ei, pulley_radius=args.radius,
                                       dl_range=np.reshape(args.dl_range, (-1, 2)))
        kw = dict(c=args.c, dl_samples=args.dl_samples, prbm_error=not args.no_prbm_error)
        t0 = time.perf_counter()
        if args.scheduler == "local":
            r = atlas.design_sweep(**grid_kw, **kw)
        else:
            r = atlas.design_sweep_distributed(
                **grid_kw, scheduler=args.scheduler, n_workers=args.workers, chunk_seconds=args.chunk_seconds,
                progress=functools.partial(atlas.progress_bar, label="design-sweep"), **kw)
        dt = time.perf_counter() - t0
        n = len(r["l_b"])
        ok = np.asarray(r["valid_samples"]) > 0
        err = np.asarray(r["prbm_stiffness_error"])
        fin = np.isfinite(err)
        print(f"design-sweep: {n} designs x {args.dl_samples} carriage positions in {dt:.1f} s; "
              f"{int(ok.sum())} with a valid position; max PRBM dtau/dDelta error "
              f"{np.max(err[fin]) if fin.any() else float('nan'):.4g}")
        if args.out:
            design_arrays: Dict[str, Any] = {k: np.asarray(v) for k, v in r.items()}
            np.savez(args.out, **design_arrays)
            print(f"design-sweep: written to {args.out}")
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
