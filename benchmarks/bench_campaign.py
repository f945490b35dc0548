"""Campaign throughput on this machine: runs per minute (simulate + replay) of the 120 s
stability-margin runs and of the 900 s nominal runs on a LocalCluster, and the engine's own
per-run overhead (wall-clock not spent inside the runs, and a no-op task's round trip).

Usage: python benchmarks/bench_campaign.py [--short N] [--nominal N] [--workers N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from distributed import Client, LocalCluster

from sdanc_ground.campaign.campaign import run_campaign
from sdanc_ground.campaign.spec import load_spec


def _noop(i: int) -> int:
    return i


def measure(spec_name: str, sets: list[str], runs: int, address: str, workers: int) -> None:
    spec = load_spec(spec_name, sets, runs=runs)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_campaign(spec, Path(tmp) / "c", scheduler=address)
        elapsed = time.perf_counter() - t0
    t = result.table
    inside = float(t["wall_s"].sum())
    per_run = inside / len(t)
    # wall-clock the workers did not spend inside runs: scheduling, row writes, the first
    # import in each worker, the tail where one worker idles, compaction and the report
    overhead = max(0.0, (elapsed * workers - inside) / len(t))
    print(f"{spec_name:<18} {len(t):4d} runs in {elapsed:7.1f} s: "
          f"{60.0 * len(t) / elapsed:6.1f} runs/min on {workers} workers; "
          f"{per_run:6.2f} s per run inside the worker; engine + collection "
          f"{overhead:5.2f} s per run ({100.0 * overhead / per_run:4.1f} % of a run)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--short", type=int, default=8, help="stability-margin runs (120 s each)")
    ap.add_argument("--nominal", type=int, default=2, help="nominal spin-down runs (900 s)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        n = 200
        t0 = time.perf_counter()
        client.gather(client.map(_noop, range(n), pure=False))
        rt = (time.perf_counter() - t0) / n
        print(f"no-op task round trip: {1000.0 * rt:.2f} ms per task ({n} tasks)")
        # all short runs at the paper's 2.5 W: one sweep point, --short runs
        measure("stability-margin", ["sweep.dissipation.power_w=[2.5]"], args.short,
                cluster.scheduler_address, args.workers)
        measure("spin-down-dispersed", [], args.nominal, cluster.scheduler_address, args.workers)


if __name__ == "__main__":
    main()
