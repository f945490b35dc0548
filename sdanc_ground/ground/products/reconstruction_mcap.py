"""``reconstruction.mcap``: the recording's telemetry and the ground estimates in one file.

Open it in Foxglove (with ``docs/foxglove-layout.json``) to plot onboard, rerun and ground
estimates together:

* the telemetry channels (``/sdanc/<kind>``) as the recording has them. An intact MCAP input is
  copied record for record (``mcap_records``): its schemas and channels with their ids, its
  attachments such as the DBC, its chunks as they are (compressed bytes untouched, so every
  message keeps its ``log_time``, ``publish_time``, ``sequence`` and data), messages outside
  chunks into new chunks. A CAN log, or an MCAP whose framing was damaged (bad CRC, truncation,
  garbage), is first re-encoded from its decoded frames by the project's MCAP writer, with the
  decoder's receive times, and that file is copied;
* the ground channels ``/sdanc/ground/rerun``, ``/sdanc/ground/best`` and
  ``/sdanc/ground/anomalies`` (``ground_channels``; ids after the input's), in new chunks placed
  between the copied ones by log time: before each copied chunk, the ground messages earlier
  than its first message. Their JSON texts are built ``BLOCK_CYCLES`` cycles at a time, so
  neither the telemetry nor the ground messages are ever held whole. On a long pass the data
  section is written in two halves on two cores (cut at the input's middle chunk; the second
  half by a worker into a part file, ``mcap_part``, then copied in): the file is the same;
* metadata: ``sdanc`` (the recording's metadata, as decoded) and ``sdanc_ground`` (this product:
  software version, input, how the telemetry was carried over).

Message times of the ground channels: a control cycle's SCLK is mapped to the recording's
receive time through the telemetry itself. The cycle's own accelerometer sample or housekeeping
message gives it (the earliest ``log_time`` of the two); a cycle with neither (a filled gap)
takes the nearest cycle that has one, shifted by their SCLK difference (1 ms of SCLK = 1 ms of
receive time). The times are then made non-decreasing, as Foxglove expects. An anomaly's time is
that of its first cycle. (A pass is assumed not to cross the 2^32 ms SCLK wrap, 49.7 days.)
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from functools import partial
from pathlib import Path
from tempfile import TemporaryDirectory
from typing import NamedTuple

import numpy as np
import pandas as pd
from mcap.opcode import Opcode
from mcap.records import Channel, Schema

from telemetry_schemas import dbc_text

from ... import software_version
from ...parallel import Beside, beside
from ...telemetry.mcap_channels import METADATA_NAME, topic_of
from ...telemetry.mcap_output import DATA_AT
from ...telemetry.mcap_writer import McapWriter
from ...telemetry.recording import CLOCK_KINDS, Recording
from ..events import Anomaly
from . import mcap_records as mr
from .ground_channels import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    anomaly_message,
    ground_channels,
    table_messages,
)
from .mcap_part import McapPart

FILE_NAME = "reconstruction.mcap"
PRODUCT_METADATA_NAME = "sdanc_ground"
FRAMING_DAMAGE = ("bad_crc", "truncated", "garbage", "oversized")
"""Decode issue kinds after which an MCAP is re-encoded from its frames rather than copied (the
library would fail on them, or inflate an oversized chunk whole)."""
CLOCK_TOPICS = tuple(topic_of(kind) for kind in CLOCK_KINDS)
"""Telemetry channels that carry one message per control cycle with its ``sclk_ms``."""
BLOCK_CYCLES = 1024
"""Cycles whose ground messages are built at once: large enough for the per-column bulk
conversion to pay, small enough to keep about 1.5 MB of texts (about a chunk's worth)."""
_SCLK = re.compile(rb'"sclk_ms"\s*:\s*(-?[0-9]+)')
"""The ``sclk_ms`` of a clock message: a top-level integer of both schemas, the only key so
named, with or without JSON's optional white space (other writers put a space after the colon;
the tests check the cycle times against ``json.loads`` of the messages)."""
_NS_PER_MS = 1_000_000
_GROUND_KEYS = ("rerun", "best", "anomalies")


def copies_input(recording: Recording) -> bool:
    """True when the telemetry is copied from the input file as it is (an intact MCAP)."""
    return recording.format == "mcap" and not any(
        issue.kind in FRAMING_DAMAGE for issue in recording.report.issues
    )


def write_reconstruction_mcap(out_dir: Path, *, rec: pd.DataFrame, anomalies: Sequence[Anomaly],
                              recording: Recording, metadata: Mapping[str, str],
                              input_path: Path, telemetry: Path | None = None,
                              split_min_chunks: int | None = None,
                              timeout_s: float = 600.0) -> Path:
    """Write ``reconstruction.mcap`` into ``out_dir``; returns its path (see the module doc).

    rec: the reconstruction table (columns ``t``, ``sclk_ms`` and those the ground schemas
    name); anomalies: in any order; recording: the decoded input (format, frames); metadata:
    the recording's metadata fit to carry on (a v1 recording's truth already cut away);
    telemetry: where the input is not copied, its frames already re-encoded as an MCAP
    (``write_telemetry``; None: re-encoded here from ``recording``'s frames).
    split_min_chunks: the telemetry's chunks from which the data section is written in two
    halves, the second by a forked worker (None: never); timeout_s: the longest that worker may
    stay silent before it is killed and its half written here, s.
    """
    path = out_dir / FILE_NAME
    # a pipe or device was read once by the decoder: it cannot be copied from
    copied = copies_input(recording) and input_path.is_file()
    with TemporaryDirectory(dir=out_dir) as tmp:
        source = input_path
        if not copied:
            source = telemetry or Path(tmp) / "telemetry.mcap"
            if telemetry is None:
                write_telemetry(source, recording)
        # the clock from the decoded frames: the same pairs the file's messages carry, with no
        # second parse of every message (where the recording has no receive times, the rewrite
        # made them: read them back)
        decoded = recording.clock_pairs()
        with open(source, "rb") as f:
            schemas, channels, scanned, cuts = _scan(f, clock=decoded is None)
        clock = scanned if decoded is None else decoded
        cycle_times = cycle_log_times(rec["sclk_ms"].to_numpy(), *clock)
        cut = cuts[len(cuts) // 2] if split_min_chunks is not None \
            and len(cuts) >= max(split_min_chunks, 2) else None
        second: Beside | None = None
        with open(source, "rb") as f, open(path, "wb") as stream:
            out = mr.McapOut(stream, library=f"sdanc-ground/{software_version()}")
            try:
                for schema in schemas.values():
                    out.schema(schema)
                for channel in channels.values():
                    out.channel(channel)
                ids = _ground_definitions(out, max(schemas, default=0),
                                          max(channels, default=0))
                ground = partial(_ground_messages, ids, rec, anomalies, cycle_times,
                                 input_path.name)
                if cut is not None:  # forked before this process starts a compression thread
                    second = beside(_second_half, source, Path(tmp) / "second.part", cut,
                                    ground, timeout_s=timeout_s)
                if second is None:
                    _copy_data(f, out, ground())
                else:
                    _copy_data(f, out, ground(), stop=cut)
                    out.append(second.result())
                    second = None
                if metadata:
                    out.metadata(METADATA_NAME, metadata)
                out.metadata(PRODUCT_METADATA_NAME, {
                    "software_version": software_version(),
                    "input": input_path.name,
                    "input_format": recording.format,
                    "telemetry": "copied from the input" if copied
                    else "re-encoded from the decoded frames",
                })
                out.finish()
            finally:
                out.close()  # the compression thread ends on every path
                if second is not None:
                    second.cancel()
    return path


class Cut(NamedTuple):
    """Where the data section may be cut: a Chunk record's offset, and the log time (ns) below
    which the sequential write has taken every ground message when it reaches that chunk (the
    largest bound it had: chunks need not start in time order)."""

    offset: int
    since: int


def _second_half(source: Path, part_path: Path, cut: Cut,
                 ground: Callable[..., Iterator[_Block]]) -> mr.Part:
    """The data section from ``cut`` on, as the sequential write continues it there, written to
    ``part_path`` (in the worker)."""
    out = McapPart(part_path)
    try:
        with open(source, "rb") as f:
            _copy_data(f, out, ground(since=cut.since), at=cut.offset)
        return out.done()
    finally:
        out.close()


def _scan(f, clock: bool = True) -> tuple[dict[int, Schema], dict[int, Channel],
                                          tuple[np.ndarray, np.ndarray], list[Cut]]:
    """The input's schemas and channels by id, (where ``clock``; else empty) the (sclk_ms,
    log_time) pairs of its per-cycle channels, and where each of its chunks could cut the data
    section: a first pass over its records."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    sclk: list[int] = []
    log: list[int] = []

    def definitions(records: Sequence[tuple[int, bytes]]) -> None:
        for opcode, body in records:
            if opcode == Opcode.SCHEMA:
                schema = mr.parse(opcode, body)
                schemas.setdefault(schema.id, schema)
            elif opcode == Opcode.CHANNEL:
                channel = mr.parse(opcode, body)
                channels.setdefault(channel.id, channel)

    def times(records: bytes, index: Mapping[int, np.ndarray]) -> None:
        if not clock:
            return
        for channel_id, entries in index.items():
            if channels[channel_id].topic in CLOCK_TOPICS:
                for log_time, at in entries.tolist():
                    sclk.append(int(_SCLK.search(records, at + DATA_AT).group(1)))
                    log.append(log_time)

    def walk(records: bytes) -> None:
        index, others = mr.message_index(records)
        definitions(others)
        times(records, {channel: np.array(e, dtype=np.int64) for channel, e in index.items()})

    cuts: list[Cut] = []
    bound: int | None = None  # the largest time _copy_data's ground_until has been given
    for opcode, offset, body, indexes in mr.data_section(f):
        if opcode == Opcode.CHUNK:
            head = mr.chunk_head(body)
            bound = head.message_start_time if bound is None \
                else max(bound, head.message_start_time)
            cuts.append(Cut(offset, bound))
            entries = dict(map(mr.index_entries, indexes))
            if entries and set(entries) <= set(channels):  # indexed, defined outside: no walk
                if clock:
                    times(mr.chunk_body(body, head), entries)
            else:
                walk(mr.chunk_body(body, head))
        elif opcode == Opcode.MESSAGE:
            record = mr.RECORD_HEAD.pack(opcode, len(body)) + body
            after = mr.MESSAGE_HEAD.unpack_from(record)[4] + 1
            bound = after if bound is None else max(bound, after)
            walk(record)
        else:
            definitions([(opcode, body)])
    clock_pairs = (np.array(sclk, dtype=np.int64), np.array(log, dtype=np.int64))
    return schemas, channels, clock_pairs, cuts


class _Block(NamedTuple):
    """Ground messages in log-time order: channel ids, sequences, log times (ns), data."""

    channels: np.ndarray
    sequences: np.ndarray
    log_times: np.ndarray
    data: list[bytes]

    def split(self, k: int) -> tuple[_Block, _Block]:
        """The first k messages and the rest."""
        return (_Block(self.channels[:k], self.sequences[:k], self.log_times[:k], self.data[:k]),
                _Block(self.channels[k:], self.sequences[k:], self.log_times[k:], self.data[k:]))


def _copy_data(f, out: mr.McapOut, ground: Iterator[_Block], at: int | None = None,
               stop: Cut | None = None) -> None:
    """The second pass: the input's attachments and chunks (with their message indexes) copied,
    its messages outside chunks and the ``ground`` messages into new chunks, ordered by log
    time as the module doc says. From the record at offset ``at`` (None: the first; ``ground``
    then starts at that record's ``Cut.since``) up to the chunk ``stop`` (None: the end; the
    ground messages below its ``since``)."""
    builder = mr.ChunkBuilder()
    block = next(ground, None)

    def ground_until(bound: int | None) -> None:
        """Move the ground messages earlier than ``bound`` (ns; None: all) into chunks."""
        nonlocal block, builder
        while block is not None:
            k = len(block.data) if bound is None else int(
                np.searchsorted(block.log_times, bound, "left"))
            now, rest = block.split(k)
            builder.add(*now)
            if builder.size >= mr.CHUNK_SIZE:
                out.new_chunk(builder)
                builder = mr.ChunkBuilder()
            if rest.data:
                block = rest
                return
            block = next(ground, None)

    for opcode, _, body, indexes in mr.data_section(f, at, None if stop is None else stop.offset):
        if opcode == Opcode.CHUNK:
            head = mr.chunk_head(body)
            ground_until(head.message_start_time)
            out.new_chunk(builder)
            builder = mr.ChunkBuilder()
            out.copy_chunk(body, head, indexes)
        elif opcode == Opcode.MESSAGE:
            record = mr.RECORD_HEAD.pack(opcode, len(body)) + body
            channel, _, log_time = mr.MESSAGE_HEAD.unpack_from(record)[2:5]
            ground_until(log_time + 1)
            builder.add_record(channel, log_time, record)
        elif opcode == Opcode.ATTACHMENT:
            out.attachment(body)
    ground_until(None if stop is None else stop.since)
    out.new_chunk(builder)


def cycle_log_times(cycle_sclk_ms: np.ndarray, sclk_ms: np.ndarray,
                    log_time_ns: np.ndarray) -> np.ndarray:
    """Receive time (ns) of each control cycle from (sclk_ms, log_time_ns) telemetry pairs.

    A cycle with pairs of its own takes their earliest log time; one without takes the nearest
    cycle with pairs, shifted by the SCLK difference. The result is made non-decreasing.
    """
    cycles = np.asarray(cycle_sclk_ms, dtype=np.int64)
    order = np.lexsort((log_time_ns, sclk_ms))
    known, first = np.unique(sclk_ms[order], return_index=True)
    known_log = log_time_ns[order][first]
    right = np.clip(np.searchsorted(known, cycles), 0, len(known) - 1)
    left = np.clip(right - 1, 0, len(known) - 1)
    nearest = np.where(np.abs(known[left] - cycles) < np.abs(known[right] - cycles), left, right)
    times = known_log[nearest] + (cycles - known[nearest]) * _NS_PER_MS
    return np.maximum.accumulate(np.maximum(times, 0))


def _ground_definitions(out: mr.McapOut, last_schema: int, last_channel: int) -> dict[str, int]:
    """Write the ground schemas and channels with ids after the input's; their channel ids."""
    ids = {}
    for i, key in enumerate(_GROUND_KEYS, start=1):
        channel = ground_channels()[key]
        out.schema(Schema(id=last_schema + i, name=channel.schema_name, encoding=SCHEMA_ENCODING,
                          data=channel.schema_data))
        out.channel(Channel(id=last_channel + i, topic=channel.topic,
                            message_encoding=MESSAGE_ENCODING, schema_id=last_schema + i,
                            metadata={}))
        ids[key] = last_channel + i
    return ids


def _ground_messages(ids: Mapping[str, int], rec: pd.DataFrame, anomalies: Sequence[Anomaly],
                     cycle_times: np.ndarray, file_name: str, since: int | None = None
                     ) -> Iterator[_Block]:
    """The ground messages in log-time order (among equal times: rerun, best, anomalies), built
    ``BLOCK_CYCLES`` cycles at a time; from log time ``since`` (ns) on where given (the blocks
    and their cuts as the whole stream has them: a block wholly before is skipped unbuilt)."""
    channels = ground_channels()
    t = rec["t"].to_numpy()
    events = []
    for a in anomalies:
        j = int(np.clip(np.searchsorted(t, a.t_start), 0, len(t) - 1))
        at = int(cycle_times[j] + round((a.t_start - t[j]) * 1e9))
        events.append((at, anomaly_message(a, at, file_name)))
    events.sort(key=lambda e: e[0])
    event_times = np.array([at for at, _ in events], dtype=np.int64)
    columns = {name: rec[name].to_numpy() for name in rec.columns}
    n, done = len(rec), 0
    for start in range(0, max(n, 1), BLOCK_CYCLES):
        stop = min(start + BLOCK_CYCLES, n)
        times = cycle_times[start:stop]
        upto = len(events) if stop >= n else max(
            done, int(np.searchsorted(event_times, times[-1], "right")))
        k, m = stop - start, upto - done
        if since is not None and stop < n and times[-1] < since:
            done = upto  # every message of the block is earlier (its events too)
            continue
        log_times = np.concatenate((times, times, event_times[done:upto]))
        order = np.argsort(log_times, kind="stable")
        data = [*table_messages(channels["rerun"], columns, start, stop),
                *table_messages(channels["best"], columns, start, stop),
                *(d for _, d in events[done:upto])]
        channel = np.repeat(np.array([ids[key] for key in _GROUND_KEYS], dtype=np.uint16),
                            [k, k, m])
        sequence = np.concatenate((np.arange(start, stop), np.arange(start, stop),
                                   np.arange(done, upto)))
        block = _Block(channel[order], sequence[order], log_times[order],
                       [data[i] for i in order.tolist()])
        if since is not None:
            block = block.split(int(np.searchsorted(block.log_times, since, "left")))[1]
            since = None  # every later block is at least as late as this one's last message
        yield block
        done = upto


def write_telemetry(path: Path, recording: Recording) -> None:
    """The decoded recording as an MCAP at ``path``, written from its columns a block at a time
    (frame objects only for a log without receive times, a block of them at a time)."""
    writer = McapWriter(path, metadata={}, dbc_text=dbc_text())
    try:
        if recording.columns.log_times_ns is not None:
            writer.write_columns(recording.columns)
        else:
            for block in recording.columns.view().blocks():
                writer.write(block)
    except BaseException:
        writer.abort()
        raise
    writer.close()
