"""``sdanc-ground detectors``: the anomaly kinds, and every detector threshold with its default."""

from __future__ import annotations

import json

import click

from ..ground.detectors.registry import catalogue


def _range(lo: float | None, hi: float | None) -> str:
    if lo is None and hi is None:
        return ""
    return f"[{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"


@click.command("detectors")
@click.option("--json", "as_json", is_flag=True, help="Print the listing as JSON.")
def detectors_cmd(as_json: bool) -> None:
    """List the anomaly kinds (detector, severity) and each detector's settings.

    Set a threshold for a replay with --set detectors.<detector>.<field>=value.
    """
    cat = catalogue()
    if as_json:
        click.echo(json.dumps(cat, indent=2))
        return
    rows = [(k["kind"], k["detector"], k["severity"], k["what"]) for k in cat["kinds"]]
    _table(("kind", "detector", "severity", "meaning"), rows)
    for name, det in cat["detectors"].items():
        click.echo(f"\ndetectors.{name}  ({', '.join(det['kinds'])})")
        rows = [(f["key"].rsplit(".", 1)[1], f"{f['default']:g}", f["unit"],
                 _range(f["lo"], f["hi"]), f["reason"]) for f in det["fields"]]
        if rows:
            _table(("field", "default", "unit", "range", "reason"), rows, indent="  ")
        else:
            click.echo("  (no settings)")


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]], indent: str = "") -> None:
    """Left-aligned columns; the last one is not padded."""
    widths = [max(len(str(r[c])) for r in (header, *rows)) for c in range(len(header) - 1)]
    for row in (header, *rows):
        cells = [f"{str(v):<{w}}" for v, w in zip(row, widths, strict=False)]
        click.echo(indent + "  ".join([*cells, str(row[-1])]).rstrip())
