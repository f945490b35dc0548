"""``sdanc-ground campaign``, ``campaigns`` and ``replay-batch``: many runs on Dask."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..campaign.batch import run_batch
from ..campaign.builtins import describe_specs
from ..campaign.campaign import run_campaign
from ..campaign.progress import Progress
from ..campaign.run import run_one
from ..campaign.spec import check_size, load_spec
from ..errors import UsageError
from .listing import aligned

INTERRUPTED_EXIT = 130
"""The shell's code for a command stopped by SIGINT."""


def _progress(total: int, already: int, quiet: bool) -> Progress:
    return Progress(total, already, sys.stderr, bar=not quiet and sys.stderr.isatty())


@click.command("campaign")
@click.argument("spec_source", metavar="SPEC")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="output directory (runs.parquet, campaign.html, spec.toml)")
@click.option("--runs", type=int, default=None, help="runs per sweep point (overrides the spec)")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
              help="override a spec key (runs=, seed=, sweep.KEY=, dispersions.KEY=) or a key of "
                   "the base scenario (e.g. duration_s=60) (repeatable)")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="an existing Dask scheduler, e.g. tcp://host:8786 (default: a LocalCluster)")
@click.option("--workers", type=int, default=None,
              help="LocalCluster workers (default: one per core)")
@click.option("--resume", is_flag=True, help="run only the runs missing from --out")
@click.option("--yes", is_flag=True, help="allow more runs than the safety maximum")
@click.option("--run", "run_index", type=int, default=None, metavar="I",
              help="run only run I, here, writing all its files into --out")
@click.option("--quiet", is_flag=True, help="no progress bar")
def campaign_cmd(spec_source: str, out_dir: Path, runs: int | None, sets: tuple[str, ...],
                 scheduler: str | None, workers: int | None, resume: bool, yes: bool,
                 run_index: int | None, quiet: bool) -> None:
    """Run the campaign SPEC (a built-in name or a TOML file) on Dask distributed.

    One row per run in runs.parquet (values, outcome from truth, ground results, status), written
    as runs finish; campaign.html with the figures. Ctrl-C keeps the finished rows; --resume
    completes them. Exit codes: 0 done, 2 bad spec, 130 interrupted.
    """
    spec = load_spec(spec_source, sets, runs)
    if run_index is not None:
        if not 0 <= run_index < spec.total_runs:
            raise UsageError(f"--run {run_index}: the campaign has runs 0..{spec.total_runs - 1}")
        row = run_one(spec, run_index, out_dir)
        for key in ("index", "seed", "status", "stable", "final_spin_error_rpm",
                    "peak_nutation_deg"):
            click.echo(f"{key:<22} {row[key]}")
        click.echo(f"outputs: {out_dir}")
        return
    check_size(spec, yes)
    progress = _progress(spec.total_runs, 0, quiet)

    def on_row(row: dict) -> None:
        progress.update(row)

    try:
        result = run_campaign(spec, out_dir, scheduler=scheduler, workers=workers,
                              resume=resume, on_row=on_row)
    except KeyboardInterrupt:
        click.echo(f"\n{progress.finish('interrupted')}; finished rows kept in "
                   f"{out_dir / 'runs.parquet'}; --resume completes the campaign", err=True)
        sys.exit(INTERRUPTED_EXIT)
    progress.already = len(result.table) - result.ran
    click.echo(progress.finish(f"campaign {spec.name}"))
    click.echo(f"report: {result.report_path}")


@click.command("campaigns")
def campaigns_cmd() -> None:
    """List the built-in campaigns, one line each."""
    for line in aligned(describe_specs()):
        click.echo(line)


@click.command("replay-batch")
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True,
                type=click.Path(path_type=Path))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="output directory (passes.parquet, batch.html, one folder per pass)")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="an existing Dask scheduler (default: a LocalCluster)")
@click.option("--workers", type=int, default=None, help="LocalCluster workers")
@click.option("--quiet", is_flag=True, help="no progress bar")
def replay_batch_cmd(inputs: tuple[Path, ...], out_dir: Path, scheduler: str | None,
                     workers: int | None, quiet: bool) -> None:
    """Replay every INPUT recording on Dask: one row per pass, a summary report linking each."""
    progress = _progress(len(inputs), 0, quiet)
    try:
        result = run_batch(list(inputs), out_dir, scheduler=scheduler, workers=workers,
                           on_row=progress.update)
    except KeyboardInterrupt:
        click.echo(f"\n{progress.finish('interrupted')}", err=True)
        sys.exit(INTERRUPTED_EXIT)
    click.echo(progress.finish("replay-batch"))
    click.echo(f"report: {result.report_path}")
