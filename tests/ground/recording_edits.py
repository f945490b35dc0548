"""Edits of recordings as a user would make them: MCAP with the mcap library, BLF with python-can
and cantools (the DBC of telemetry_schemas), never with this project's codecs.

An edit is a function of the list of messages in file order, each a ``Msg`` (the frame kind and
its decoded payload: the MCAP JSON object, or the CAN signals of one message).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import can
from mcap.reader import make_reader
from mcap.writer import Writer

import telemetry_schemas as ts

SCLK_WRAP = 1 << 32


@dataclass
class Msg:
    """One message: frame kind, payload (mutable), receive time ns, and the CAN id (BLF)."""

    kind: str
    data: dict
    log_time: int
    can_id: int = 0

    def clock_ms(self) -> int:
        """The spacecraft ms the message belongs to."""
        if "edge_us" in self.data:
            return self.data["edge_us"] // 1000
        if "edge_us__ms" in self.data:  # raw CAN signal (scaling off): whole ms
            return int(self.data["edge_us__ms"])
        return int(self.data.get("sclk_ms", self.data.get("sclk_ms__key", 0)))


Edit = Callable[[list[Msg]], list[Msg]]


def rewrite_mcap(src: Path, dst: Path, edit: Edit, chunk_size: int = 1024 * 1024) -> Path:
    """Copy ``src`` to ``dst`` with ``edit`` applied to its messages (schemas, channels,
    metadata and attachments kept), in chunks of ``chunk_size`` bytes (the library's default)."""
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        msgs = []
        for _schema, channel, m in reader.iter_messages(log_time_order=False):
            msgs.append(Msg(channel.topic.rsplit("/", 1)[-1], json.loads(m.data), m.log_time))
        f.seek(0)
        meta = list(make_reader(f).iter_metadata())
        f.seek(0)
        attachments = list(make_reader(f).iter_attachments())
    msgs = edit(msgs)
    with open(dst, "wb") as out:
        w = Writer(out, chunk_size=chunk_size)
        w.start(profile="", library="tests")
        schema_ids = {}
        for sid, schema in summary.schemas.items():
            schema_ids[sid] = w.register_schema(schema.name, schema.encoding, schema.data)
        channel_ids = {}
        for ch in summary.channels.values():
            channel_ids[ch.topic.rsplit("/", 1)[-1]] = w.register_channel(
                ch.topic, ch.message_encoding, schema_ids[ch.schema_id], ch.metadata)
        for i, m in enumerate(msgs):
            w.add_message(channel_ids[m.kind], log_time=m.log_time, publish_time=m.log_time,
                          data=json.dumps(m.data).encode(), sequence=i)
        for a in attachments:
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        for md in meta:
            w.add_metadata(md.name, md.metadata)
        w.finish()
    return dst


def rewrite_blf(src: Path, dst: Path, edit: Edit) -> Path:
    """Copy the BLF ``src`` to ``dst`` with ``edit`` applied to its CAN messages, decoded and
    encoded with cantools (the DBC); messages the DBC does not know are copied unchanged."""
    db = ts.load_dbc()
    msgs: list[Msg] = []
    raw: list[can.Message] = []
    for m in can.BLFReader(str(src)):
        try:
            spec = db.get_message_by_frame_id(m.arbitration_id)
        except KeyError:
            spec = None
        data = dict(db.decode_message(m.arbitration_id, m.data, scaling=False)) if spec else {}
        msgs.append(Msg(ts.message_kind(spec) if spec else "", data,
                        int(m.timestamp * 1e9), m.arbitration_id))
        raw.append(m)
    by_id = {id(x): r for x, r in zip(msgs, raw, strict=True)}
    out = edit(msgs)
    with can.BLFWriter(str(dst)) as w:
        for m in out:
            orig = by_id.get(id(m))
            if m.kind:
                payload = db.encode_message(m.can_id, m.data, scaling=False)
            else:
                payload = orig.data
            w.on_message_received(can.Message(
                timestamp=m.log_time / 1e9, arbitration_id=m.can_id, data=payload,
                is_extended_id=orig.is_extended_id if orig else False))
    return dst


# --- the edits --------------------------------------------------------------------------------


def drop_span(t0_ms: int, t1_ms: int) -> Edit:
    """Remove every message whose clock is in [t0_ms, t1_ms) (a telemetry gap)."""
    return lambda msgs: [m for m in msgs if not t0_ms <= m.clock_ms() < t1_ms]


CLOCK_FIELDS = ("sclk_ms", "sclk_ms__key")


def _shift(m: Msg, delta_ms: int) -> None:
    for name in CLOCK_FIELDS:
        if name in m.data and not (name == "sclk_ms__key" and m.kind != "clock_correlation"):
            m.data[name] = (int(m.data[name]) + delta_ms) % SCLK_WRAP
    if "sclk_ms__key" in m.data and m.kind == "housekeeping":
        m.data["sclk_ms__key"] = (int(m.data["sclk_ms__key"]) + delta_ms) % 256
    if "edge_us" in m.data:
        m.data["edge_us"] = (m.data["edge_us"] + delta_ms * 1000) % (SCLK_WRAP * 1000)
    if "edge_us__ms" in m.data:
        m.data["edge_us__ms"] = (int(m.data["edge_us__ms"]) + delta_ms) % SCLK_WRAP


def shift_clock_from(t_ms: int, delta_ms: int) -> Edit:
    """Step the spacecraft clock by ``delta_ms`` from the first message at ``t_ms`` on (in file
    order, so that the step is where the clock changed, not where it passes its old value)."""

    def edit(msgs: list[Msg]) -> list[Msg]:
        start = next(i for i, m in enumerate(msgs) if m.kind == "acc_sample"
                     and m.clock_ms() >= t_ms)
        for m in msgs[start:]:
            _shift(m, delta_ms)
        return msgs

    return edit


def shift_all(delta_ms: int) -> Edit:
    """Move the whole pass on the spacecraft clock (modulo the 2^32 wrap)."""

    def edit(msgs: list[Msg]) -> list[Msg]:
        for m in msgs:
            _shift(m, delta_ms)
        return msgs

    return edit


def jump_seq_from(t_ms: int, delta: int) -> Edit:
    """Add ``delta`` to the sequence counter from the accelerometer sample at ``t_ms`` on."""

    def edit(msgs: list[Msg]) -> list[Msg]:
        for m in msgs:
            if m.kind == "acc_sample" and m.clock_ms() >= t_ms:
                m.data["seq"] = (int(m.data["seq"]) + delta) % 256
        return msgs

    return edit


def set_field_at(t_ms: int, name: str, change: Callable[[int], int]) -> Edit:
    """Change one field of the one accelerometer sample at ``t_ms``."""

    def edit(msgs: list[Msg]) -> list[Msg]:
        for m in msgs:
            if m.kind == "acc_sample" and m.clock_ms() == t_ms:
                m.data[name] = change(int(m.data[name]))
                break
        return msgs

    return edit


def duplicate_and_swap(t_ms: int) -> Edit:
    """Send the accelerometer sample at ``t_ms`` twice and swap the next two samples."""

    def edit(msgs: list[Msg]) -> list[Msg]:
        acc = [i for i, m in enumerate(msgs) if m.kind == "acc_sample" and m.clock_ms() >= t_ms]
        i, j, k = acc[0], acc[1], acc[2]
        msgs[j], msgs[k] = msgs[k], msgs[j]
        msgs.insert(i + 1, Msg(msgs[i].kind, dict(msgs[i].data), msgs[i].log_time,
                               msgs[i].can_id))
        return msgs

    return edit
