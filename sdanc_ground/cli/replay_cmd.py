"""``sdanc-ground replay``: the post-pass analysis of one recording."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..ground.events import SEVERITIES, severity_rank
from .listing import aligned
from .paths import check_input, check_output_dir, reading
from .telemetry_cmds import max_chunk_option


@click.command("replay")
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="output directory")
@click.option("--params", "params_file", type=click.Path(dir_okay=False, path_type=Path),
              help="TOML with [controller]/[sensors]/[actuators] keys to rerun with (what-if)")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="override a parameter, e.g. --set controller.deadband_final_mrad=3 or "
                   "--set detectors.dissipation.limit_w=2.0 (repeatable)")
@click.option("--fail-on", type=click.Choice(SEVERITIES), default="critical", show_default=True,
              help="exit 1 when an anomaly at or above this severity is found")
@click.option("--quiet", is_flag=True, help="no progress bar and no summary table")
@max_chunk_option
def replay_cmd(input_path: Path, out_dir: Path, params_file: Path | None,
               overrides: tuple[str, ...], fail_on: str, quiet: bool,
               max_chunk_mb: float | None) -> None:
    """Decode INPUT (MCAP or a CAN log), rerun the SDANC, smooth, detect anomalies, report.

    Writes reconstruction.csv/.parquet, anomalies.json, report.html and PNG figures into --out.
    Exit codes: 0 done, 1 anomalies at or above --fail-on, 2 usage, 3 nothing decodable.
    """
    from ..ground.configure import worker_settings
    from ..ground.decode_ahead import decode_ahead

    check_input(input_path)
    check_output_dir(out_dir, "--out")
    # the decode starts in a worker before the analysis stack is imported (a second of one core)
    decoded = decode_ahead(input_path, max_chunk_mb, worker_settings(params_file, overrides))
    from ..ground.replay import replay  # the analysis stack: imported only when it runs

    show = not quiet and sys.stderr.isatty()
    with click.progressbar(length=100, label="replay", file=sys.stderr, hidden=not show,
                           item_show_func=lambda s: s) as bar:
        state = {"done": 0}

        def progress(stage: str, fraction: float) -> None:
            step = int(fraction * 100) - state["done"]
            bar.label = f"replay: {stage}"
            if step > 0:
                bar.update(step)
                state["done"] += step

        with reading(input_path):
            result = replay(input_path, out_dir, params_file=params_file, overrides=overrides,
                            progress=progress, max_chunk_mb=max_chunk_mb, decoded=decoded)
    if not quiet:
        for line in aligned(result.summary):
            click.echo(line)
        for a in result.anomalies:
            if a.severity != "info":
                click.echo(f"  {a.severity:<8} {a.kind:<24} {a.t_start:9.2f} s  {a.summary}")
        click.echo(f"report: {result.report_path}")
    else:
        click.echo(str(result.report_path))
    worst = result.worst_severity()
    if worst is not None and severity_rank(worst) >= severity_rank(fail_on):
        sys.exit(1)
