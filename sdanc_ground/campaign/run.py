"""One campaign run as a pure function of (spec, index): simulate, replay, judge, one row.

``run_task`` is what a Dask worker executes: it runs in a scratch directory, turns an exception
of the run into a failed row (with its error line and seed), and keeps the run's files under
the campaign's ``runs/`` folder when the spec's keep policy says so.
"""

from __future__ import annotations

import shlex
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from ..errors import SdancError
from ..ground.replay import replay
from ..simulate import save_run, simulate
from .outcome import GROUND_COLUMNS, TRUTH_COLUMNS, ground_outcome, truth_outcome
from .spec import CampaignSpec, plan

ENGINE_COLUMNS = {"run_s": "float64", "run_cpu_s": "float64", "wall_s": "float64",
                  "worker": "string"}
"""Columns that depend on the machine, not the run (tests compare tables without them):
``run_s`` and ``run_cpu_s`` the wall-clock and CPU time (s) of the run itself (simulate, save,
replay, judge), ``wall_s`` the whole task (scratch space and kept files too), ``worker`` its
address."""

RUN_FAILURES = (SdancError, OSError, ArithmeticError, ValueError)
"""What a run of a dispersed campaign may legitimately raise, recorded as a failed row: the
project's own errors (a scenario refused, the plant leaving its model's domain, an unreadable
recording), the disk, and numerical failures (numpy's LinAlgError is a ValueError). Anything else
is a coding error: it leaves the task, so tests see it, and the engine still records the run as
failed once its retries are spent (``engine.run_tasks``)."""

WARM_MODULES = ("sdanc_ground.campaign.run", "sdanc_ground.campaign.batch",
                "matplotlib.backends.backend_agg", "pyarrow.pandas_compat")
"""What a worker imports once before its first task: the simulate and replay stacks (through
this module and batch) and the two that a first run would otherwise load lazily (the PNG
backend of the replay report, pandas' parquet bridge). About 1.2 s of CPU, once per worker."""


def run_dir_name(index: int) -> str:
    return f"run-{index:06d}"


def rerun_command(spec: CampaignSpec, index: int) -> str:
    """The one command that reruns run ``index`` alone, with byte-identical outputs."""
    parts = ["sdanc-ground", "campaign", spec.source]
    for item in spec.cli_sets:
        parts += ["--set", item]
    parts += ["--run", str(index), "--out", run_dir_name(index)]
    return shlex.join(parts)


def run_one(spec: CampaignSpec, index: int, out_dir: Path) -> dict[str, Any]:
    """Run ``index`` into ``out_dir`` (simulation files, and the replay in ``out_dir/replay``);
    returns its row without the engine columns. Raises what the run raises."""
    p = plan(spec, index)
    scenario = p.scenario(spec)
    sim = simulate(scenario)
    save_run(sim, out_dir, tuple(scenario.section("telemetry")["formats"]))
    row: dict[str, Any] = {"index": index, "seed": p.seed, **p.values, "status": "ok",
                           "error": "", "rerun": rerun_command(spec, index)}
    row.update(truth_outcome(sim))
    if spec.replay:
        result = replay(out_dir / "telemetry.mcap", out_dir / "replay")
        row.update(ground_outcome(result, sim.truth))
    return row


def failed_row(spec: CampaignSpec, index: int, error: str) -> dict[str, Any]:
    """The row of a run that raised: its values and seed, status failed and the error line."""
    p = plan(spec, index)
    return {"index": index, "seed": p.seed, **p.values, "status": "failed",
            "error": error.splitlines()[0] if error else "failed",
            "rerun": rerun_command(spec, index)}


def worker_name() -> str:
    """The Dask worker's address, or 'local' outside a worker."""
    from distributed import get_worker

    try:
        return get_worker().address
    except ValueError:  # not inside a Dask worker (--run, or a direct call)
        return "local"


def run_task(spec: CampaignSpec, index: int, campaign_dir: str) -> dict[str, Any]:
    """A Dask task: run ``index`` in scratch space and return its full row (never raises for a
    failure of the run itself, ``RUN_FAILURES``: that becomes a failed row)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"sdanc-{run_dir_name(index)}-") as scratch:
        work = Path(scratch) / "run"
        r0, c0 = time.perf_counter(), time.thread_time()
        try:
            row = run_one(spec, index, work)
        except RUN_FAILURES as exc:  # the run failed: recorded, the campaign goes on
            row = failed_row(spec, index, f"{type(exc).__name__}: {exc}")
        row["run_s"] = time.perf_counter() - r0
        row["run_cpu_s"] = time.thread_time() - c0
        keep = spec.keep == "all" or (spec.keep == "failed" and row["status"] == "failed")
        if keep and work.exists():
            target = Path(campaign_dir) / "runs" / run_dir_name(index)
            shutil.rmtree(target, ignore_errors=True)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.move(str(work), str(target))
    row["wall_s"] = time.perf_counter() - t0
    row["worker"] = worker_name()
    return row


def column_types(spec: CampaignSpec) -> dict[str, str]:
    """Every runs.parquet column in order, with its dtype (values: float, bool or string)."""
    cols: dict[str, str] = {"index": "int64", "seed": "int64"}
    example = plan(spec, 0).values
    for name in spec.value_columns():
        v = example[name]
        cols[name] = "boolean" if isinstance(v, bool) else (
            "float64" if isinstance(v, int | float) else "string")
    cols.update({"status": "string", "error": "string", "rerun": "string"})
    cols.update(TRUTH_COLUMNS)
    if spec.replay:
        cols.update(GROUND_COLUMNS)
    cols.update(ENGINE_COLUMNS)
    return cols
