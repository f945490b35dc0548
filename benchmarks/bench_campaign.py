"""Campaign throughput on this machine and the engine's own per-run overhead.

Runs per minute (simulate + replay) of the 120 s stability-margin runs and of the 900 s nominal
runs on a LocalCluster, and what the engine adds beyond the runs' own compute, from a campaign
of >= 40 runs. Each row records the run's own wall-clock (``run_s``) and CPU time
(``run_cpu_s``: simulate, save, replay, judge); the engine's overhead per run is

- wall: (campaign wall-clock x workers - sum of run_s) / runs, which counts the warm-up of each
  worker, the idle tail, the client's row handling, compaction and the report, but also every
  second another job on a shared machine took from the workers: an upper bound;
- CPU: (CPU time of every process of the cluster - sum of run_cpu_s) / runs, the client and
  scheduler process and the nanny and worker processes, read with psutil: what the engine
  itself burns, whatever the load. The report (once per campaign, matplotlib) is also
  shown apart.

Usage: python benchmarks/bench_campaign.py [--short N] [--nominal N] [--workers N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import dask
import psutil
from distributed import Client, LocalCluster

from sdanc_ground.campaign.campaign import run_campaign
from sdanc_ground.campaign.engine import QUIET_CLUSTER
from sdanc_ground.campaign.report import write_campaign_report
from sdanc_ground.campaign.run import rerun_command
from sdanc_ground.campaign.spec import load_spec

REFERENCE_RUN = "a 120 s run"


def _noop(i: int) -> int:
    return i


def cluster_cpu_s() -> tuple[float, float]:
    """User + system CPU time (s) of this process (client and scheduler) and of all its
    children (nannies, workers)."""
    me = psutil.Process()
    own = sum(me.cpu_times()[:2])
    children = 0.0
    for p in me.children(recursive=True):
        try:
            children += sum(p.cpu_times()[:2])
        except psutil.NoSuchProcess:
            continue
    return own, children


def measure(spec_name: str, sets: list[str], runs: int, address: str, workers: int,
            reference_cpu_s: float | None = None) -> float:
    """Run the campaign, print its throughput and overheads; returns the mean run CPU (s)."""
    spec = load_spec(spec_name, sets, runs=runs)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "c"
        (client0, workers0), t0 = cluster_cpu_s(), time.perf_counter()
        result = run_campaign(spec, out, scheduler=address)
        elapsed = time.perf_counter() - t0
        client1, workers1 = cluster_cpu_s()
        client_cpu, cpu = client1 - client0, client1 - client0 + workers1 - workers0
        c0 = time.process_time()
        write_campaign_report(spec, result.table, out, rerun_command(spec, 0))
        report_cpu = time.process_time() - c0
    t = result.table
    n = len(t)
    run_wall, run_cpu = float(t["run_s"].sum()), float(t["run_cpu_s"].sum())
    wall_over = (elapsed * workers - run_wall) / n
    cpu_over = (cpu - run_cpu) / n
    steady = cpu_over - report_cpu / n
    client_steady = (client_cpu - report_cpu) / n
    ref = reference_cpu_s or run_cpu / n
    print(f"{spec_name:<19} {n:4d} runs in {elapsed:7.1f} s on {workers} workers: "
          f"{60.0 * n / elapsed:6.1f} runs/min; per run {run_wall / n:6.2f} s wall, "
          f"{run_cpu / n:5.2f} s CPU inside the run")
    print(f"{'':<19} engine overhead per run: CPU {cpu_over:6.3f} s "
          f"({100.0 * cpu_over / ref:4.1f} % of {REFERENCE_RUN}'s CPU), of which "
          f"{steady:6.3f} s without the report ({report_cpu:4.2f} s once), "
          f"{client_steady:6.3f} s in the client and scheduler; "
          f"wall {wall_over:6.2f} s ({100.0 * wall_over / (run_wall / n):4.1f} % of a run's "
          f"wall, load included)")
    return run_cpu / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--short", type=int, default=48,
                    help="stability-margin runs (120 s each) for the overhead, >= 40")
    ap.add_argument("--nominal", type=int, default=4, help="nominal spin-down runs (900 s)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--dask-defaults", action="store_true",
                    help="the cluster with Dask's default settings, not the engine's QUIET_CLUSTER")
    args = ap.parse_args()
    settings = {} if args.dask_defaults else QUIET_CLUSTER
    with dask.config.set(settings), \
            LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                         dashboard_address=None) as cluster, Client(cluster) as client:
        n = 400
        t0 = time.perf_counter()
        client.gather(client.map(_noop, range(n), pure=False))
        rt = (time.perf_counter() - t0) / n
        print(f"no-op task, mapped in one batch: {1000.0 * rt:.2f} ms per task ({n} tasks)")
        print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        # all short runs at the paper's 2.5 W: one sweep point, --short runs
        short_cpu = measure("stability-margin", ["sweep.dissipation.power_w=[2.5]"],
                            args.short, cluster.scheduler_address, args.workers)
        if args.nominal:
            measure("spin-down-dispersed", [], args.nominal, cluster.scheduler_address,
                    args.workers, reference_cpu_s=short_cpu)
        print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
