"""The wire contract: the CAN database ``sdanc.dbc`` and the JSON Schemas of the MCAP channels.

Encoders and decoders are driven by these files (DESIGN.md principle 2). This module only finds
and loads them; it knows nothing of frames.

DBC naming convention (also stated in the DBC's own comment):

* a signal named after a frame field carries that field (``sclk_ms``, ``omega_x_hat``);
* ``<field>__<part>`` signals are parts of one field, summed after scaling
  (``edge_us = edge_us__ms + edge_us__us``, ``utc_ns = utc_ns__s + utc_ns__ns``);
* ``<field>__key`` signals repeat the low bits of a field already carried by part 0 of a
  multi-message frame, to pair its messages; they are not values of their own.

Message attributes ``FrameKind``, ``FramePart`` (0-based) and ``FrameParts`` name the frame kind a
message belongs to and its place among the messages of that frame.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import cantools

SCHEMA_DIR = Path(__file__).resolve().parent
DBC_PATH = SCHEMA_DIR / "sdanc.dbc"
SCHEMA_VERSION = "1.1.0"
"""Version of the wire contract; equals the DBC's ``SchemaVersion`` attribute (checked by tests)."""

SIGNAL_ROLES = ("value", "part", "key")


@lru_cache(maxsize=1)
def load_dbc() -> cantools.database.can.Database:
    """The CAN database, parsed once per process (treat it as read-only)."""
    return cantools.database.load_file(str(DBC_PATH), strict=True)


def dbc_text() -> str:
    """The DBC file's text (embedded verbatim in MCAP recordings)."""
    return DBC_PATH.read_text(encoding="utf-8")


def schema_path(kind: str) -> Path:
    """Path of the JSON Schema of one frame kind's MCAP channel (``<kind>.schema.json``)."""
    return SCHEMA_DIR / f"{kind}.schema.json"


def signal_field(signal_name: str) -> tuple[str, str]:
    """Split a DBC signal name into (frame field, role), role one of ``SIGNAL_ROLES``."""
    field, sep, suffix = signal_name.partition("__")
    if not sep:
        return field, "value"
    return field, "key" if suffix == "key" else "part"


def message_kind(message) -> str:
    """The ``FrameKind`` attribute of a cantools message ("" when it has none)."""
    attr = message.dbc.attributes.get("FrameKind") if message.dbc else None
    return attr.value if attr is not None else ""


def message_part(message) -> tuple[int, int]:
    """(``FramePart``, ``FrameParts``) of a cantools message: its place in a multi-message frame."""
    attrs = message.dbc.attributes if message.dbc else {}
    part = attrs["FramePart"].value if "FramePart" in attrs else 0
    parts = attrs["FrameParts"].value if "FrameParts" in attrs else 1
    return int(part), int(parts)


def kind_fields(kind: str) -> list[str]:
    """Frame fields the DBC carries for one frame kind, in message then signal order."""
    out: list[str] = []
    for message in sorted(load_dbc().messages, key=lambda m: message_part(m)[0]):
        if message_kind(message) != kind:
            continue
        for signal in message.signals:
            field, role = signal_field(signal.name)
            if role != "key" and field not in out:
                out.append(field)
    return out


def dbc_schema_version() -> str:
    """The ``SchemaVersion`` attribute of the DBC."""
    return str(load_dbc().dbc.attributes["SchemaVersion"].value)
