"""``sdanc-ground simulate`` and ``sdanc-ground scenarios``."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .listing import aligned
from .paths import check_output_dir, writing

FORMATS = ("mcap", "blf", "asc", "log", "csv", "trc")


def _formats(value: str) -> tuple[str, ...]:
    chosen = tuple(f.strip() for f in value.split(",") if f.strip())
    bad = [f for f in chosen if f not in FORMATS]
    if bad:
        raise click.BadParameter(f"unknown format {bad[0]!r}; choose from {', '.join(FORMATS)}")
    return chosen


@click.command("simulate")
@click.argument("scenario")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="output directory")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="override a scenario key, e.g. --set initial.spin_rpm=65 (repeatable)")
@click.option("--seed", type=int, default=None, help="seed of every random draw (dispersions)")
@click.option("--formats", default="mcap", show_default=True,
              help="telemetry formats, any of mcap,blf,asc,log,csv,trc")
@click.option("--quiet", is_flag=True, help="no progress bar, paths only")
def simulate_cmd(scenario: str, out_dir: Path, overrides: tuple[str, ...], seed: int | None,
                 formats: str, quiet: bool) -> None:
    """Run SCENARIO (a built-in name or a TOML file) in closed loop and write its outputs.

    Writes truth.csv (SI: s, rad/s, deg, rpm, J, N*m*s, W), onboard.csv, scenario.toml (the fully
    resolved scenario that reproduces the run) and telemetry.mcap plus the chosen CAN logs.
    """
    from ..scenario import load_scenario  # the simulator: imported only when it runs
    from ..simulate import simulate_to

    chosen = _formats(formats)
    check_output_dir(out_dir, "--out")
    sc = load_scenario(scenario, overrides, seed)
    show = not quiet and sys.stderr.isatty()
    with click.progressbar(length=1000, label=f"simulating {sc.name} ({sc.duration_s:g} s)",
                           file=sys.stderr, hidden=not show) as bar:
        done = [0]

        def progress(fraction: float) -> None:
            step = int(fraction * 1000) - done[0]
            if step > 0:
                bar.update(step)
                done[0] += step

        with writing(out_dir, "--out"):
            paths = simulate_to(sc, out_dir, chosen, progress)
    for path in paths:
        click.echo(str(path))


@click.command("scenarios")
def scenarios_cmd() -> None:
    """List the built-in scenarios, one line each."""
    from ..scenario import describe_builtins

    for line in aligned(describe_builtins()):
        click.echo(line)
