"""``sdanc-ground inspect``, ``decode`` and ``convert``: recordings in, facts and files out."""

from __future__ import annotations

import json
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import click

from ..errors import UsageError
from ..telemetry.recording import Recording
from ..telemetry.stream import FORMATS, Scan, open_stream, scan_stream, write_stream
from .paths import check_input, check_output_file, reading, writing

MAX_ISSUES_SHOWN = 20
EPOCH = datetime(1970, 1, 1, tzinfo=UTC)

max_chunk_option = click.option(
    "--max-chunk-mb", type=click.FloatRange(min=0.0, min_open=True), default=None,
    help="cap on the decompressed size of one MCAP chunk or BLF container, MiB; a larger one is "
         "skipped and counted as damage (default: the reader's, from our writer's largest)")


def read_input(path: Path, max_chunk_mb: float | None = None) -> Recording:
    """``open_stream`` behind the input boundary: unreadable input is one line, exit code 3."""
    check_input(path)
    with reading(path):
        return open_stream(path, max_chunk_mb=max_chunk_mb)


def scan_input(path: Path, max_chunk_mb: float | None = None) -> Scan:
    """``scan_stream`` behind the input boundary (``inspect`` only counts: no frame is kept)."""
    check_input(path)
    with reading(path):
        return scan_stream(path, max_chunk_mb=max_chunk_mb)


def _utc_text(ns: int) -> str:
    """ISO 8601 UTC of a time in ns since 1970, or a note when no calendar date has it."""
    try:
        stamp = EPOCH + timedelta(microseconds=ns // 1000)
    except OverflowError:
        return f"out of range ({ns} ns since 1970)"
    return stamp.strftime("%Y-%m-%dT%H:%M:%S") + f".{(ns % 1_000_000_000) // 1_000_000:03d}Z"


def summary(rec: Scan) -> dict[str, Any]:
    """What ``inspect`` shows, JSON-ready."""
    corr = rec.clock
    span: dict[str, Any] = {"sclk_first_ms": rec.sclk_first_ms, "sclk_last_ms": rec.sclk_last_ms,
                            "duration_s": (rec.sclk_last_ms - rec.sclk_first_ms) / 1000.0}
    if corr is not None:
        first = corr.utc_ns + (span["sclk_first_ms"] - corr.sclk_ms) * 1_000_000
        last = corr.utc_ns + (span["sclk_last_ms"] - corr.sclk_ms) * 1_000_000
        span.update(utc_first=_utc_text(first), utc_last=_utc_text(last))
    else:
        span.update(utc_first=None, utc_last=None)
    return {
        "file": rec.report.source,
        "format": rec.format,
        "schema_version": rec.report.schema_version,
        "span": span,
        "frames_by_kind": dict(sorted(rec.report.frames_by_kind.items())),
        "metadata_keys": sorted(rec.metadata),
        "decode": rec.report.to_dict(),
    }


@click.command("inspect")
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="print one JSON document")
@max_chunk_option
def inspect_cmd(input_path: Path, as_json: bool, max_chunk_mb: float | None) -> None:
    """Format, schema version, time span, frames per kind and the DecodeReport of INPUT."""
    info = summary(scan_input(input_path, max_chunk_mb))
    if as_json:
        click.echo(json.dumps(info, indent=2))
        return
    span = info["span"]
    rep = info["decode"]
    click.echo(f"file            {info['file']}")
    click.echo(f"format          {info['format']}  (schema {info['schema_version'] or '?'})")
    click.echo(f"SCLK            {span['sclk_first_ms']} .. {span['sclk_last_ms']} ms "
               f"({span['duration_s']:.3f} s)")
    if span["utc_first"]:
        click.echo(f"UTC             {span['utc_first']} .. {span['utc_last']}")
    else:
        click.echo("UTC             unknown (no clock correlation frame)")
    click.echo(f"frames          {rep['frames_kept']} kept, {rep['records_lost']} records "
               f"unreadable, {rep['samples_missing']} accelerometer samples missing")
    for kind, n in info["frames_by_kind"].items():
        click.echo(f"  {kind:<18}{n:>9}")
    if info["metadata_keys"]:
        click.echo(f"metadata        {', '.join(info['metadata_keys'])}")
    if not rep["issues"]:
        click.echo("issues          none")
        return
    counts = ", ".join(f"{k} {v}" for k, v in rep["issue_counts"].items())
    click.echo(f"issues          {counts}")
    for issue in rep["issues"][:MAX_ISSUES_SHOWN]:
        lost = f" ({issue['frames_lost']} lost)" if issue["frames_lost"] else ""
        click.echo(f"  {issue['kind']:<14} {issue['where']}: {issue['detail']}{lost}")
    if len(rep["issues"]) > MAX_ISSUES_SHOWN:
        click.echo(f"  ... {len(rep['issues']) - MAX_ISSUES_SHOWN} more (use --json)")


@click.command("decode")
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.option("--out", "out_path", required=True, type=click.Path(path_type=Path),
              help="FRAMES.csv or FRAMES.parquet")
@max_chunk_option
def decode_cmd(input_path: Path, out_path: Path, max_chunk_mb: float | None) -> None:
    """Decode INPUT into a table, one row per frame in engineering units.

    Columns: kind, sclk_ms, sclk_s, utc, then every signal (rad/s, rad/s^2, rad, mrad, us, ms,
    raw counts); empty where a frame kind has no such signal. Prints the decode summary and the
    loss per frame kind (kept, lost, sent, or unknown) on stderr.
    """
    from ..telemetry.table import columns_table

    suffix = out_path.suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise UsageError(f"--out {out_path}: must end in .csv or .parquet")
    check_output_file(out_path, "--out")
    rec = read_input(input_path, max_chunk_mb)
    table = columns_table(rec.columns)
    with writing(out_path, "--out"):
        out_path.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".csv":
            table.to_csv(out_path, index=False)
        else:
            table.to_parquet(out_path, index=False)
    rep = rec.report
    click.echo(f"{out_path}: {len(table)} frames from {input_path} ({rec.format}); "
               f"{len(rep.issues)} decode issues, {rep.frames_lost} frames lost", err=True)
    for line in loss_lines(rec, str(input_path)):
        click.echo(line, err=True)


def loss_lines(rec: Recording, source: str) -> list[str]:
    """The loss per frame kind, one line each (kept, lost, sent; "unknown" where not inferable),
    from the pass timeline as the replay counts it; ``rec.report.loss_by_kind`` is set too.
    Without a timeline (fewer than two accelerometer samples) every loss is unknown: one line."""
    from ..errors import InputUnreadableError
    from ..ground.cycles import assemble
    from ..ground.loss import loss_by_kind
    from ..telemetry.contract import wire

    try:
        cycles = assemble(rec.columns, wire().acc_counter_bits, source,
                          placement=rec.placement)
    except InputUnreadableError as exc:  # no timeline to count against
        return [f"loss per kind unknown: {exc}"]
    rec.report.loss_by_kind = {k.kind: k.to_dict()
                               for k in loss_by_kind(cycles, rec.report.frames_by_kind)}
    lines = [f"  {'frame kind':<18}{'kept':>9}{'lost':>9}{'sent':>9}  inferred from"]
    for kind, v in rec.report.loss_by_kind.items():
        lines.append(f"  {kind:<18}{v['kept']:>9}{v['lost']:>9}{v['sent']:>9}  "
                     f"{v['inferred_from']}")
    return lines


@click.command("convert")
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.argument("output_path", metavar="OUTPUT", type=click.Path(path_type=Path))
@click.option("--to", "fmt", type=click.Choice(FORMATS), default=None,
              help="output format (default: from OUTPUT's suffix)")
def convert_cmd(input_path: Path, output_path: Path, fmt: str | None) -> None:
    """Convert a recording to another format (e.g. BLF to MCAP for Foxglove).

    Every intact frame is carried over; MCAP metadata goes along when the target is MCAP. Log
    timestamps are rewritten from the clock correlation (CAN formats alter them).
    """
    fmt = fmt or output_path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise UsageError(f"{output_path}: cannot tell the output format from the suffix; "
                         f"use --to with one of {', '.join(FORMATS)}")
    check_output_file(output_path, "OUTPUT")
    rec = read_input(input_path)
    metadata = dict(rec.metadata)
    metadata.setdefault("converted_from", f"{input_path.name} ({rec.format})")
    with writing(output_path, "OUTPUT"):
        output_path.parent.mkdir(parents=True, exist_ok=True)
        write_stream(rec.frames, output_path, fmt, metadata)
    rep = rec.report
    click.echo(f"{output_path}: {len(rec.frames)} frames ({rec.format} -> {fmt}); "
               f"{len(rep.issues)} decode issues in the input, {rep.frames_lost} frames lost",
               err=True)
