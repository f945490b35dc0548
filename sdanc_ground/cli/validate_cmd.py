"""``sdanc-ground validate``: the paper's claims, number by number."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click


@click.command("validate")
@click.option("--json", "as_json", is_flag=True, help="print the rows as a JSON list")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("out/validate"), show_default=True, help="where the figures go")
@click.option("--workers", type=click.IntRange(1, 8), default=2, show_default=True,
              help="processes for the convergence grid")
def validate_cmd(as_json: bool, out_dir: Path, workers: int) -> None:
    """Run the paper's cases; print claim, paper's value, ours, pass/fail; exit 1 on a failure.

    Also writes figures like the paper's Figs. 4-10 (PNG, units on the axes) into --out.
    """
    from ..validate import Validation  # the paper's cases: imported only when they run

    def progress(message: str) -> None:
        if not as_json and sys.stderr.isatty():
            click.echo(f"... {message}", err=True)

    v = Validation(workers=workers, progress=progress)
    rows = v.rows()
    figures = v.write_figures(out_dir)
    if as_json:
        click.echo(json.dumps([r.to_dict() for r in rows], indent=2))
    else:
        for r in rows:
            mark = "PASS" if r.passed else "FAIL"
            click.echo(f"{r.id:>2} {mark}  {r.claim}\n        paper: {r.paper}\n"
                       f"        ours:  {r.measured}")
        click.echo(f"figures: {out_dir} ({len(figures)} PNG)")
    if not all(r.passed for r in rows):
        sys.exit(1)
