"""The MCAP channels of a recording, as the wire contract's JSON Schemas define them.

One channel per frame kind: topic ``/sdanc/<kind>``, schema encoding ``jsonschema`` (the schema
file ``telemetry_schemas/<kind>.schema.json`` verbatim), message encoding ``json`` (one JSON object
per frame, its keys the schema's properties). Writer and reader both take the field names, their
order and their JSON types from the schema files (DESIGN.md principle 2); the frame dataclasses must
agree with them, which :func:`channel_specs` checks once per process.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from functools import lru_cache

from telemetry_schemas import SCHEMA_VERSION, schema_path

from .frames import FRAME_TYPES

TOPIC_PREFIX = "/sdanc/"
SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"
METADATA_NAME = "sdanc"
"""Name of the MCAP metadata record that carries schema_version, software_version, scenario..."""
DBC_ATTACHMENT_NAME = "sdanc.dbc"
DBC_MEDIA_TYPE = "text/plain"
SEQUENCE_NOTE = "stream_index"
"""Value of the metadata key ``message_sequence``: each message's MCAP ``sequence`` field is its
index in the recording's stream (mod 2^32), over all channels."""

_PY_TYPES = {"integer": "int", "number": "float", "boolean": "bool"}


@dataclass(frozen=True)
class ChannelSpec:
    """One channel: its frame kind and class, topic, schema and the JSON fields in order."""

    kind: str
    cls: type
    topic: str
    schema_name: str
    schema_data: bytes
    fields: tuple[str, ...]
    json_types: tuple[str, ...]  # "integer", "number" or "boolean", parallel to ``fields``


def topic_of(kind: str) -> str:
    """The MCAP topic of a frame kind (``/sdanc/acc_sample``)."""
    return TOPIC_PREFIX + kind


@lru_cache(maxsize=1)
def channel_specs() -> tuple[ChannelSpec, ...]:
    """The channels, in ``FRAME_TYPES`` order, loaded from the schema files and checked.

    Raises RuntimeError when a schema file and its frame dataclass disagree (a broken install or
    a contract change made on one side only; the schema tests say which).
    """
    specs = []
    for cls in FRAME_TYPES:
        kind = cls.KIND
        path = schema_path(kind)
        data = path.read_bytes()
        schema = json.loads(data)
        props = schema["properties"]
        names = tuple(props)
        types = tuple(props[name]["type"] for name in names)
        expected = tuple((f.name, str(f.type)) for f in fields(cls))
        found = tuple((name, _PY_TYPES.get(t, t)) for name, t in zip(names, types, strict=True))
        if found != expected:
            raise RuntimeError(
                f"{path}: properties {found} do not match the {cls.__name__} fields {expected}"
            )
        if SCHEMA_VERSION not in schema.get("$id", ""):
            raise RuntimeError(f"{path}: $id does not carry schema version {SCHEMA_VERSION}")
        specs.append(
            ChannelSpec(
                kind=kind,
                cls=cls,
                topic=topic_of(kind),
                schema_name=f"sdanc.{kind}",
                schema_data=data,
                fields=names,
                json_types=types,
            )
        )
    return tuple(specs)


def specs_by_topic() -> dict[str, ChannelSpec]:
    """The channels keyed by topic."""
    return {spec.topic: spec for spec in channel_specs()}
