"""Golden fixtures: the code still reproduces them (bytes, decoded tables, reports), and an
independent decode with python-can readers + cantools + the shipped DBC agrees signal by signal."""

from __future__ import annotations

import json

import can
import pytest

import telemetry_schemas as ts
from fixtures.regenerate import (
    DAMAGED,
    GOLDEN,
    MANIFEST,
    report_json,
    simulated_frames,
    table_csv,
    write_fixture,
)
from sdanc_ground.telemetry.frames import FRAME_BY_KIND
from sdanc_ground.telemetry.stream import FORMATS, open_stream
from sdanc_ground.telemetry.table import frames_table

DAMAGED_FILES = sorted(p.name for p in DAMAGED.iterdir()
                       if not p.name.endswith((".csv", ".json")) or p.suffix == ".csv"
                       and not p.name.endswith(".frames.csv"))
READERS = {"blf": can.BLFReader, "asc": can.ASCReader, "log": can.CanutilsLogReader,
           "csv": can.CSVReader, "trc": can.TRCReader}


@pytest.fixture(scope="module")
def frames():
    """The golden frames, as the MCAP decoder reads them (independent of the CAN decoder and of
    the simulator's current behaviour)."""
    return open_stream(GOLDEN / "run.mcap").frames


def test_manifest_lists_every_file() -> None:
    manifest = json.loads(MANIFEST.read_text())
    assert {f"run.{fmt}" for fmt in FORMATS} <= set(manifest["files"])
    assert {f"damaged/{n}" for n in DAMAGED_FILES} == {
        k for k in manifest["files"] if k.startswith("damaged/")}


def test_the_frame_source_still_reproduces_the_fixtures() -> None:
    """The simulator (or synthetic generator) named in the manifest still makes these frames.
    After an intended change of the simulator, run ``make fixtures`` and commit the result."""
    table = frames_table(simulated_frames()).to_csv(index=False, lineterminator="\n")
    assert table == (GOLDEN / "frames.csv").read_text(), "fixtures are stale: make fixtures"


@pytest.mark.parametrize("fmt", FORMATS)
def test_writers_reproduce_the_golden_bytes(tmp_path, frames, fmt) -> None:
    path = tmp_path / f"run.{fmt}"
    write_fixture(frames, path, fmt)
    assert path.read_bytes() == (GOLDEN / f"run.{fmt}").read_bytes()


@pytest.mark.parametrize("fmt", FORMATS)
def test_golden_decodes_to_the_golden_table_and_report(fmt) -> None:
    path = GOLDEN / f"run.{fmt}"
    assert table_csv(path) == (GOLDEN / "frames.csv").read_text()
    assert report_json(path) == json.loads((GOLDEN / f"report.{fmt}.json").read_text())


CLEAN = "sclk_wrap."
"""The timeline case that is no damage: the pass crosses the 2^32 SCLK wrap, which the DBC
documents (every frame kept, nothing to report)."""


@pytest.mark.parametrize("name", DAMAGED_FILES)
def test_damaged_copies_decode_as_recorded(name) -> None:
    path = DAMAGED / name
    assert table_csv(path) == (DAMAGED / f"{name}.frames.csv").read_text()
    expected = json.loads((DAMAGED / f"{name}.report.json").read_text())
    assert report_json(path) == expected
    if name.startswith(CLEAN):
        assert not expected["issues"] and expected["frames_kept"] == len(simulated_frames())
    else:
        assert expected["issues"], "a damaged copy must report its damage"


@pytest.mark.parametrize("name", [n for n in DAMAGED_FILES if not n.startswith(CLEAN)])
def test_damaged_copies_keep_the_intact_head(frames, name) -> None:
    """Frames before the damage survive: the decoded frames start with the golden ones."""
    kept = open_stream(DAMAGED / name).frames
    head = 0
    while head < len(kept) and kept[head] == frames[head]:
        head += 1
    assert head >= 0.25 * len(frames), f"only {head} frames before the damage kept"


def _independent_frames(fmt: str) -> list:
    """python-can reader + cantools decode + DBC attributes, without the project's decoder."""
    db = ts.load_dbc()
    out, pending = [], {}
    kwargs = {"relative_timestamp": False} if fmt == "asc" else {}
    reader = READERS[fmt](str(GOLDEN / f"run.{fmt}"), **kwargs)
    for msg in reader:
        message = db.get_message_by_frame_id(msg.arbitration_id)
        kind = ts.message_kind(message)
        part, parts = ts.message_part(message)
        signals = message.decode(bytes(msg.data), decode_choices=False)
        if kind == "schema_version":
            assert (signals["schema_major"], signals["schema_minor"],
                    signals["schema_patch"]) == (1, 1, 0)
            continue
        collected = pending.setdefault(kind, {}) if part else pending.__setitem__(kind, {}) or \
            pending[kind]
        for name, value in signals.items():
            field, role = ts.signal_field(name)
            if role == "key":
                assert collected[field] % (1 << message.get_signal_by_name(name).length) == value
            elif role == "part":
                collected[field] = collected.get(field, 0) + value
            else:
                collected[field] = value
        if part == parts - 1:
            cls = FRAME_BY_KIND[kind]
            types = {f: t for f, t in cls.__annotations__.items() if f != "KIND"}
            conv = {"bool": bool, "int": int, "float": float}
            out.append(cls(**{f: conv[t](collected[f]) for f, t in types.items()}))
            del pending[kind]
    return out


@pytest.mark.parametrize("fmt", ["blf", "asc", "log", "csv", "trc"])
def test_cantools_and_python_can_alone_agree(frames, fmt) -> None:
    assert _independent_frames(fmt) == frames
