"""The hostile corpus: small files and command lines for every class of issue 10.

``build(directory)`` writes the inputs and returns one ``Case`` per command to try. A case says
what a user runs and what must come back: the exit codes allowed (2 usage, 3 unreadable, 0/1
salvageable), and for salvageable damage the frames that must survive (``min_frames``: what
the mcap and python-can readers recover, known by construction: every bomb and poisoned value
is added to or replaces a known message of the golden pass).
"""

from __future__ import annotations

import json
import os
import shlex
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

from fixtures.regenerate import GOLDEN

from . import mcap_build as mb

MIB = 1 << 20
BOMB_BYTES = 4 << 30
"""Inflated size of the zstd bombs: above any address-space limit, yet 128 KiB on disk."""
SMALL_BOMB_BYTES = 96 * MIB  # what the lz4 and zlib bombs inflate to: cheap to build, still
# far above --max-chunk-mb 4 and the peak RSS a capped reader needs
CHUNK_CAP_MB = 4  # the --max-chunk-mb given with the small bombs: our chunks are far below it
BOMB_RSS_MB = 300.0  # peak RSS of a reader that skips a bomb (inspect needs ~50 MiB)
RSS_MB = 1024.0  # the bound on any input up to 100 MB
SCAN_RSS_MB = 512.0  # inspect keeps no frame: the million-frame log needs ~270 MiB, flat in length
DEEP = 100_000  # nesting depth of the deep JSON and TOML: far beyond Python's recursion limit
TILES = 602  # copies of the golden pass in the million-frame log (1662 frames each)
GOLDEN_FRAMES = 1662  # frames of fixtures/golden/run.*; checked against the files in the tests
DETECTOR_KEY = "dissipation_limit_w"
PARSE_TIMEOUT_S = 60.0  # a case that reads a small input; generous on a loaded 2-core machine
LARGE_TIMEOUT_S = 600.0  # the million-frame log: ~85 MB of text
STALL_CASE_TIMEOUT_S = 90.0  # a case on a pipe that stalls: the reader's own stall timeout first


@dataclass(frozen=True)
class Case:
    """One command line and what it must do."""

    name: str
    argv: tuple[str, ...]  # after ``sdanc-ground``; for ``shell`` cases one bash line
    exit_codes: frozenset[int]
    min_frames: int | None = None  # inspect --json must report at least this many frames kept
    clean: bool = False  # a valid file: no decode issue at all
    shell: bool = False
    timeout_s: float = PARSE_TIMEOUT_S
    rss_mb: float = RSS_MB


def _codes(*codes: int) -> frozenset[int]:
    return frozenset(codes)


USAGE, UNREADABLE, SALVAGE, REPLAYED = _codes(2), _codes(3), _codes(0), _codes(0, 1)


def build(d: Path) -> list[Case]:
    """Write the corpus of small inputs into ``d`` (~6 MB, ~3 s) and return its cases."""
    d.mkdir(parents=True, exist_ok=True)
    return [*_unbounded(d), *_bombs(d), *_values(d), *_options(d), *_paths(d),
            *_conformance(d)]


def _inspect(name: str, path: Path, codes=SALVAGE, min_frames: int | None = GOLDEN_FRAMES,
             **kw) -> Case:
    return Case(name, ("inspect", "--json", str(path)), codes, min_frames, **kw)


# --- unbounded inputs: devices, FIFOs, pipes ----------------------------------------------------


def _unbounded(d: Path) -> list[Case]:
    cases = []
    for suffix in ("blf", "log"):
        link = d / f"zero.{suffix}"
        link.symlink_to("/dev/zero")
        cases.append(Case(f"dev_zero_{suffix}", ("inspect", str(link)), UNREADABLE,
                          timeout_s=STALL_CASE_TIMEOUT_S))
    silent = d / "silent.log"
    os.mkfifo(silent)
    cases.append(Case("fifo_no_writer", ("inspect", str(silent)), UNREADABLE,
                      timeout_s=STALL_CASE_TIMEOUT_S))
    for suffix in ("log", "blf", "mcap"):
        fifo = d / f"once.{suffix}"
        os.mkfifo(fifo)
        src = shlex.quote(str(GOLDEN / f"run.{suffix}"))
        line = (f"(cat {src}; sleep 600) > {shlex.quote(str(fifo))} & "
                f"exec {{cmd}} inspect --json {shlex.quote(str(fifo))}")
        # the writer stays open: the reader must stop at its stall timeout and keep the frames
        cases.append(Case(f"fifo_writes_once_{suffix}", (line,), _codes(0, 3), GOLDEN_FRAMES,
                          shell=True, timeout_s=STALL_CASE_TIMEOUT_S))
        cases.append(Case(f"process_substitution_{suffix}",
                          (f"exec {{cmd}} inspect --json <(cat {src})",), SALVAGE,
                          GOLDEN_FRAMES, shell=True))
    for suffix in ("blf", "mcap"):  # an intact MCAP is copied into reconstruction.mcap: not a pipe
        src = shlex.quote(str(GOLDEN / f"run.{suffix}"))
        out = shlex.quote(str(d / f"replay_pipe_{suffix}"))
        cases.append(Case(f"process_substitution_replay_{suffix}",
                          (f"exec {{cmd}} replay <(cat {src}) --out {out} --quiet",), REPLAYED,
                          shell=True))
    return cases


# --- decompression bombs ------------------------------------------------------------------------


def _bombs(d: Path) -> list[Case]:
    golden = GOLDEN / "run.mcap"
    zstd = {
        "honest": (mb.zstd_rle_bomb(BOMB_BYTES, BOMB_BYTES), BOMB_BYTES),
        "lying": (mb.zstd_rle_bomb(BOMB_BYTES, 4096), 4096),
        "lying_chunk": (mb.zstd_rle_bomb(BOMB_BYTES, BOMB_BYTES), 4096),
        "absent": (mb.zstd_rle_bomb(BOMB_BYTES, None), BOMB_BYTES),
        "absent_lying": (mb.zstd_rle_bomb(BOMB_BYTES, None), 4096),
    }
    cases = []
    for how, (frame, usize) in zstd.items():
        path = d / f"bomb_zstd_{how}.mcap"
        path.write_bytes(mb.with_bomb_chunk(golden, "zstd", frame, usize))
        cases.append(_inspect(f"bomb_zstd_{how}", path, rss_mb=BOMB_RSS_MB))
    capped = ("--max-chunk-mb", str(CHUNK_CAP_MB))
    path = d / "bomb_lz4_lying.mcap"
    path.write_bytes(mb.with_bomb_chunk(golden, "lz4", mb.lz4_bomb(SMALL_BOMB_BYTES), 4096))
    cases.append(Case("bomb_lz4_lying", ("inspect", "--json", *capped, str(path)), SALVAGE,
                      GOLDEN_FRAMES, rss_mb=BOMB_RSS_MB))
    small = d / "bomb_zstd_small_capped.mcap"
    small.write_bytes(mb.with_bomb_chunk(golden, "zstd", mb.zstd_rle_bomb(
        SMALL_BOMB_BYTES, SMALL_BOMB_BYTES), SMALL_BOMB_BYTES))
    cases.append(Case("bomb_zstd_capped_by_option", ("inspect", "--json", *capped, str(small)),
                      SALVAGE, GOLDEN_FRAMES, rss_mb=BOMB_RSS_MB))
    cases.append(Case("bomb_zstd_replay", ("replay", str(small), "--out", str(d / "bomb_out"),
                                           "--quiet", *capped), REPLAYED))
    for how, declared in (("honest", SMALL_BOMB_BYTES), ("lying", 32 * 1024)):
        path = d / f"bomb_zlib_{how}.blf"
        path.write_bytes(blf_with_bomb(GOLDEN / "run.blf", SMALL_BOMB_BYTES, declared))
        cases.append(Case(f"bomb_blf_zlib_{how}", ("inspect", "--json", *capped, str(path)),
                          SALVAGE, GOLDEN_FRAMES, rss_mb=BOMB_RSS_MB))
    return cases


def blf_with_bomb(path: Path, size: int, declared: int) -> bytes:
    """``path`` with a zlib LOG_CONTAINER of ``size`` zero bytes (declaring ``declared``) before
    its first container (python-can's container layout: base header, method, size)."""
    data = path.read_bytes()
    (hsize,) = struct.unpack_from("<I", data, 4)
    z = zlib.compressobj(9)
    block = bytes(1 << 22)
    payload = b"".join(z.compress(block[:min(len(block), size - s)])
                       for s in range(0, size, len(block))) + z.flush()
    osize = 16 + 16 + len(payload)
    obj = (struct.pack("<4sHHII", b"LOBJ", 16, 1, osize, 10) + struct.pack("<H6xL4x", 2, declared)
           + payload + bytes(osize % 4))
    return data[:hsize] + obj + data[hsize:]


# --- values: huge, non-finite, deeply nested ----------------------------------------------------


def _poisoned(d: Path, name: str, topic: str, field: str, text: str) -> Path:
    """The golden MCAP with one message of ``topic`` whose ``field`` is the JSON ``text``."""
    src = mb.read_source(GOLDEN / "run.mcap")
    cid = next(c for c, ch in src.channels.items() if ch[0] == topic)
    i = next(i for i, m in enumerate(src.messages) if m[0] == cid)
    doc = json.loads(src.messages[i][4])
    marker = "\x00poison\x00"
    doc[field] = marker
    data = json.dumps(doc).replace(json.dumps(marker), text).encode()
    messages = list(src.messages)
    messages[i] = (*messages[i][:4], data)
    path = d / f"{name}.mcap"
    mb.write_with_library(mb.Source(src.header, src.schemas, src.channels, messages,
                                    src.metadata), path)
    return path


def deep_toml(key: str = "v") -> str:
    return f"{key} = " + "[" * DEEP + "]" * DEEP + "\n"


def _values(d: Path) -> list[Case]:
    cases = []
    poisons = {
        "int_2_70": ("/sdanc/acc_sample", "acc1", str(2**70)),
        "sclk_2_70": ("/sdanc/housekeeping", "sclk_ms", str(2**70)),
        "negative_2_70": ("/sdanc/axial_command", "on_ms", str(-(2**70))),
        "nan": ("/sdanc/housekeeping", "spin_rate_hat", "NaN"),
        "infinity": ("/sdanc/housekeeping", "omega_x_hat", "1e400"),
        "deep_json": ("/sdanc/acc_sample", "acc2", "[" * DEEP + "]" * DEEP),
        "bool_for_int": ("/sdanc/acc_sample", "seq", "true"),
    }
    for name, (topic, field, text) in poisons.items():
        path = _poisoned(d, f"value_{name}", topic, field, text)
        cases.append(_inspect(f"value_{name}", path, min_frames=GOLDEN_FRAMES - 1))
    src = mb.read_source(GOLDEN / "run.mcap")
    meta = [(n, {**md, "scenario": deep_toml("name")}) for n, md in src.metadata]
    deep_meta = d / "deep_metadata.mcap"
    mb.write_with_library(mb.Source(src.header, src.schemas, src.channels, src.messages, meta),
                          deep_meta)
    cases.append(_inspect("deep_toml_in_mcap_metadata", deep_meta))
    cases.append(Case("deep_toml_in_mcap_metadata_replay",
                      ("replay", str(deep_meta), "--out", str(d / "deep_meta_out"), "--quiet"),
                      REPLAYED))
    schemas = dict(src.schemas)
    schemas[99] = ("deep", "jsonschema", ('{"a":' * DEEP + "1" + "}" * DEEP).encode())
    channels = {**src.channels, 99: ("/extra/deep", "json", 99, {})}
    deep_schema = d / "deep_schema.mcap"
    mb.write_with_library(mb.Source(src.header, schemas, channels,
                                    [*src.messages, (99, 0, 0, 0, b"{}")], src.metadata),
                          deep_schema)
    cases.append(_inspect("deep_json_schema", deep_schema))
    params = d / "deep_params.toml"
    params.write_text(deep_toml("controller"), encoding="utf-8")
    cases.append(Case("deep_params_toml", ("replay", str(GOLDEN / "run.mcap"), "--out",
                                           str(d / "deep_params_out"), "--params", str(params)),
                      USAGE))
    scenario = d / "deep_scenario.toml"
    scenario.write_text(deep_toml("name"), encoding="utf-8")
    cases.append(Case("deep_scenario_toml", ("simulate", str(scenario), "--out",
                                             str(d / "deep_scenario_out")), USAGE))
    return cases


# --- options ------------------------------------------------------------------------------------


def _options(d: Path) -> list[Case]:
    replay = ("replay", str(GOLDEN / "run.mcap"), "--out", str(d / "opt_out"), "--quiet")
    simulate = ("simulate", "torque-free", "--out", str(d / "sim_out"), "--quiet")
    cases = [Case(f"set_detector_{n}", (*replay, "--set", f"detectors.{k}={v}"), USAGE)
             for n, k, v in (("unknown_abc", "x", "abc"), ("abc", DETECTOR_KEY, "abc"),
                             ("nan", DETECTOR_KEY, "nan"), ("1e400", DETECTOR_KEY, "1e400"),
                             ("true", DETECTOR_KEY, "true"), ("table", DETECTOR_KEY, "{a=1}"))]
    sets = {
        "scalar_then_table": ("--set", "a=1", "--set", "a.b=2"),
        "known_scalar_then_table": ("--set", "initial.spin_rpm=60", "--set",
                                    "initial.spin_rpm.x=2"),
        "dispersion_abc": ("--set", "dispersion.spin_rate_frac=abc"),
        "negative_seed": ("--seed", "-1", "--set", "dispersion.spin_rate_frac=0.1"),
        "nan": ("--set", "initial.spin_rpm=nan"),
        "1e400": ("--set", "initial.spin_rpm=1e400"),
        "true": ("--set", "initial.spin_rpm=true"),
        "no_equals": ("--set", "initial.spin_rpm"),
        "empty_key": ("--set", "=3"),
    }
    cases += [Case(f"set_{n}", (*simulate, *a), USAGE) for n, a in sets.items()]
    cases += [Case(f"replay_set_{n}", (*replay, *a), USAGE) for n, a in sets.items()
              if n in ("scalar_then_table", "nan", "1e400")]
    golden = str(GOLDEN / "run.log")
    cases += [
        Case("bad_option", ("inspect", "--bogus", golden), USAGE),
        Case("missing_out", ("replay", golden), USAGE),
        Case("max_chunk_negative", ("inspect", "--max-chunk-mb", "-1", golden), USAGE),
        Case("max_chunk_abc", ("inspect", "--max-chunk-mb", "abc", golden), USAGE),
        Case("bad_fail_on", ("replay", golden, "--out", str(d / "x"), "--fail-on", "x"), USAGE),
        Case("bad_formats", ("simulate", "torque-free", "--out", str(d / "y"), "--formats",
                             "mcap,xyz"), USAGE),
        Case("unknown_scenario", ("simulate", "no-such-scenario", "--out", str(d / "z")), USAGE),
    ]
    return cases


# --- paths --------------------------------------------------------------------------------------


def _paths(d: Path) -> list[Case]:
    afile = d / "a_file"
    afile.write_text("x", encoding="utf-8")
    adir = d / "a_dir.csv"
    adir.mkdir()
    golden = str(GOLDEN / "run.log")
    return [
        Case("input_missing", ("inspect", str(d / "missing.log")), UNREADABLE),
        Case("input_is_directory", ("inspect", str(d)), UNREADABLE),
        Case("input_under_a_file", ("inspect", str(afile / "x.log")), UNREADABLE),
        Case("replay_input_missing", ("replay", str(d / "missing.mcap"), "--out",
                                      str(d / "o")), UNREADABLE),
        Case("decode_input_missing", ("decode", str(d / "missing.blf"), "--out",
                                      str(d / "o.csv")), UNREADABLE),
        Case("replay_out_is_a_file", ("replay", golden, "--out", str(afile)), USAGE),
        Case("replay_out_under_a_file", ("replay", golden, "--out", str(afile / "sub")), USAGE),
        Case("simulate_out_is_a_file", ("simulate", "torque-free", "--out", str(afile)), USAGE),
        Case("simulate_out_under_a_file", ("simulate", "torque-free", "--out",
                                           str(afile / "a" / "b")), USAGE),
        Case("decode_out_under_a_file", ("decode", golden, "--out", str(afile / "f.csv")),
             USAGE),
        Case("decode_out_is_a_directory", ("decode", golden, "--out", str(adir)), USAGE),
        Case("convert_out_under_a_file", ("convert", golden, str(afile / "f.mcap")), USAGE),
    ]


# --- MCAP conformance ---------------------------------------------------------------------------


def _conformance(d: Path) -> list[Case]:
    golden = GOLDEN / "run.mcap"
    src = mb.read_source(golden)
    cases = []
    for name, options in mb.WRITER_VARIANTS.items():
        path = d / f"writer_{name}.mcap"
        mb.write_with_library(src, path, **options)
        cases.append(_inspect(f"mcap_writer_{name}", path, clean=True))
    plain = d / "plain.mcap"
    mb.write_with_library(src, plain, compression=mb.CompressionType.NONE)
    flat = d / "flat.mcap"
    mb.write_with_library(src, flat, use_chunking=False)
    raw = {
        "no_summary": mb.assemble(mb.data_section(golden)),
        "padded_records": mb.assemble(mb.rewrite_records(mb.data_section(plain), mb.pad)),
        "padded_unchunked": mb.assemble(mb.rewrite_records(mb.data_section(flat), mb.pad)),
        "unknown_opcodes": mb.assemble(mb.rewrite_records(mb.data_section(plain),
                                                          mb.with_unknown)),
        "unknown_opcodes_unchunked": mb.assemble(mb.rewrite_records(mb.data_section(flat),
                                                                    mb.with_unknown)),
    }
    for name, data in raw.items():
        path = d / f"raw_{name}.mcap"
        path.write_bytes(data)
        cases.append(_inspect(f"mcap_{name}", path, clean=True))
    return cases


# --- large inputs (slow) ------------------------------------------------------------------------


def million_frame_log(d: Path) -> Case:
    """A million-frame candump log, written a tile at a time (the golden pass, log times moved
    on by its length per tile: its SCLKs repeat, which the sequence checks may report)."""
    d.mkdir(parents=True, exist_ok=True)
    lines = (GOLDEN / "run.log").read_text(encoding="utf-8").splitlines()
    stamps = [float(line[1:line.index(")")]) for line in lines]
    rest = [line[line.index(")"):] for line in lines]
    span = stamps[-1] - stamps[0] + 0.001
    path = d / "million.log"
    with open(path, "w", encoding="utf-8") as f:
        for tile in range(TILES):
            shift = tile * span
            f.write("".join(f"({s + shift:.6f}{r}\n" for s, r in zip(stamps, rest, strict=True)))
    return Case("million_frame_log", ("inspect", "--json", str(path)), SALVAGE,
                GOLDEN_FRAMES * TILES, timeout_s=LARGE_TIMEOUT_S, rss_mb=SCAN_RSS_MB)
