"""``reconstruction.mcap``: the recording's telemetry and the ground estimates in one file.

Open it in Foxglove (with ``docs/foxglove-layout.json``) to plot onboard, rerun and ground
estimates together:

* the telemetry channels (``/sdanc/<kind>``) as the recording has them. An intact MCAP input is
  copied record for record with the ``mcap`` library (schemas, channels, messages with their
  ``log_time``, ``publish_time`` and ``sequence``, attachments such as the DBC). A CAN log, or an
  MCAP whose framing was damaged (bad CRC, truncation, garbage: the library cannot walk it), is
  re-encoded from its decoded frames by the project's MCAP writer, with the decoder's receive
  times;
* the ground channels ``/sdanc/ground/rerun``, ``/sdanc/ground/best`` and
  ``/sdanc/ground/anomalies`` (``ground_channels``);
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

import heapq
import json
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from tempfile import TemporaryDirectory
from typing import NamedTuple

import numpy as np
import pandas as pd
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from telemetry_schemas import dbc_text

from ... import __version__
from ...telemetry.mcap_channels import METADATA_NAME, topic_of
from ...telemetry.mcap_writer import write_mcap
from ...telemetry.recording import Recording
from ..events import Anomaly
from .ground_channels import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    anomaly_message,
    ground_channels,
    table_messages,
)

FILE_NAME = "reconstruction.mcap"
PRODUCT_METADATA_NAME = "sdanc_ground"
FRAMING_DAMAGE = ("bad_crc", "truncated", "garbage")
"""Decode issue kinds after which an MCAP is re-encoded from its frames rather than copied."""
CLOCK_TOPICS = (topic_of("acc_sample"), topic_of("housekeeping"))
"""Telemetry channels that carry one message per control cycle with its ``sclk_ms``."""
_NS_PER_MS = 1_000_000


class _Message(NamedTuple):
    channel: int
    log_time: int
    data: bytes
    publish_time: int
    sequence: int


def copies_input(recording: Recording) -> bool:
    """True when the telemetry is copied from the input file as it is (an intact MCAP)."""
    return recording.format == "mcap" and not any(
        issue.kind in FRAMING_DAMAGE for issue in recording.report.issues
    )


def write_reconstruction_mcap(out_dir: Path, *, rec: pd.DataFrame, anomalies: Sequence[Anomaly],
                              recording: Recording, metadata: Mapping[str, str],
                              input_path: Path) -> Path:
    """Write ``reconstruction.mcap`` into ``out_dir``; returns its path (see the module doc).

    rec: the reconstruction table (columns ``t``, ``sclk_ms`` and those the ground schemas
    name); anomalies: in any order; recording: the decoded input (format, frames); metadata:
    the recording's metadata fit to carry on (a v1 recording's truth already cut away).
    """
    path = out_dir / FILE_NAME
    copied = copies_input(recording)
    with TemporaryDirectory(dir=out_dir) as tmp:
        source = input_path
        if not copied:
            source = Path(tmp) / "telemetry.mcap"
            write_mcap(source, recording.frames, metadata={}, dbc_text=dbc_text(),
                       log_times_ns=recording.log_times_ns)
        with open(source, "rb") as f, open(path, "wb") as out:
            writer = Writer(out, compression=CompressionType.ZSTD)
            writer.start(profile="", library=f"sdanc-ground/{__version__}")
            telemetry, clock = _copy_definitions(make_reader(f), writer)
            cycle_times = cycle_log_times(rec["sclk_ms"].to_numpy(), *clock)
            ground = _ground_messages(writer, rec, anomalies, cycle_times, input_path.name)
            for m in heapq.merge(telemetry, ground, key=lambda m: m.log_time):
                writer.add_message(m.channel, m.log_time, m.data, m.publish_time, m.sequence)
            if metadata:
                writer.add_metadata(METADATA_NAME, dict(metadata))
            writer.add_metadata(PRODUCT_METADATA_NAME, {
                "software_version": __version__,
                "input": input_path.name,
                "input_format": recording.format,
                "telemetry": "copied from the input" if copied
                else "re-encoded from the decoded frames",
            })
            writer.finish()
    return path


def _copy_definitions(reader, writer: Writer) -> tuple[list[_Message], tuple[np.ndarray, ...]]:
    """Register the input's schemas and channels, copy its attachments; return its messages
    (in log-time order, file order among equal times, on the new channel ids) and the
    (sclk_ms, log_time) pairs of its per-cycle channels."""
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    messages: list[_Message] = []
    sclk: list[int] = []
    log: list[int] = []
    for schema, channel, message in reader.iter_messages(log_time_order=False):
        if channel.id not in channel_ids:
            schema_id = 0
            if schema is not None:
                if schema.id not in schema_ids:
                    schema_ids[schema.id] = writer.register_schema(
                        schema.name, schema.encoding, schema.data)
                schema_id = schema_ids[schema.id]
            channel_ids[channel.id] = writer.register_channel(
                channel.topic, channel.message_encoding, schema_id, dict(channel.metadata))
        messages.append(_Message(channel_ids[channel.id], message.log_time, message.data,
                                 message.publish_time, message.sequence))
        if channel.topic in CLOCK_TOPICS:
            sclk.append(json.loads(message.data)["sclk_ms"])
            log.append(message.log_time)
    for attachment in reader.iter_attachments():
        writer.add_attachment(attachment.create_time, attachment.log_time, attachment.name,
                              attachment.media_type, attachment.data)
    messages.sort(key=lambda m: m.log_time)  # stable: file order among equal times
    return messages, (np.array(sclk, dtype=np.int64), np.array(log, dtype=np.int64))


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


def _ground_messages(writer: Writer, rec: pd.DataFrame, anomalies: Sequence[Anomaly],
                     cycle_times: np.ndarray, file_name: str) -> Iterator[_Message]:
    """Register the ground channels; their messages in log-time order."""
    channels = ground_channels()
    ids = {}
    for key, channel in channels.items():
        schema_id = writer.register_schema(channel.schema_name, SCHEMA_ENCODING,
                                           channel.schema_data)
        ids[key] = writer.register_channel(channel.topic, MESSAGE_ENCODING, schema_id)
    times = cycle_times.tolist()
    per_cycle = [
        [_Message(ids[key], t, data, t, i)
         for i, (t, data) in enumerate(zip(times, table_messages(channels[key], rec),
                                           strict=True))]
        for key in ("rerun", "best")
    ]
    t = rec["t"].to_numpy()
    events = []
    for a in anomalies:
        j = int(np.clip(np.searchsorted(t, a.t_start), 0, len(t) - 1))
        at = int(cycle_times[j] + round((a.t_start - t[j]) * 1e9))
        events.append((at, anomaly_message(a, at, file_name)))
    events.sort(key=lambda e: e[0])
    anomaly_stream = [_Message(ids["anomalies"], at, data, at, i)
                      for i, (at, data) in enumerate(events)]
    return heapq.merge(*per_cycle, anomaly_stream, key=lambda m: m.log_time)
