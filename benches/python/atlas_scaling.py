"""The workspace atlas on Dask: N task points × 72 ψ (default 10⁵), timed on a LocalCluster of 1 and of
2 single-thread workers, each result checked equal, point for point, to the serial in-process run.

    .venv/bin/python benches/python/atlas_scaling.py [--points 100000] [--psi 72]

Results log (2-core shared VM, CPython 3.11.7; other builds running, so the figures are upper bounds):
* 2026-12-16 17:22 UTC, 10⁵ points × 72 ψ, machine otherwise idle (its CPU ~3× slower than on 12-12 by
  benches/kinematics.rs): serial 222.7 s (30.92 µs per point × ψ), LocalCluster 1 worker 242.6 s, 2 workers
  153.1 s (1.58×: the client, the scheduler and two workers on two cores), both equal to the serial run.
* 10⁴ points at load ~10 (four builds running): serial 37.9 s, 1 worker 53.5 s, 2 workers 27.3 s (1.96×).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from pyvsrehab import atlas


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--psi", type=int, default=72)
    a = ap.parse_args()
    pts = atlas.grid(a.points)
    t0 = time.perf_counter()
    serial = atlas.compute(pts, psi_count=a.psi, threads=1)
    t_serial = time.perf_counter() - t0
    print(f"serial (1 thread, in process): {t_serial:.1f} s for {len(pts)} points x {a.psi} psi "
          f"({t_serial / len(pts) / a.psi * 1e6:.2f} us per (point, psi))")
    times = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        d = atlas.distributed(pts, n_workers=workers, psi_count=a.psi)
        times[workers] = time.perf_counter() - t0
        same = list(d["status"]) == list(serial["status"]) and all(
            np.array_equal(np.asarray(d[k]), np.asarray(serial[k]), equal_nan=True)
            for k in atlas.KEYS if k != "status")
        print(f"LocalCluster, {workers} worker(s): {times[workers]:.1f} s (cluster start included); "
              f"equal to serial: {same}")
        if not same:
            return 1
    print(f"scaling 1 -> 2 workers: {times[1] / times[2]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
