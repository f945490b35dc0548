"""The MCAP codec: ``write_mcap`` (frames -> .mcap) and ``read_mcap`` (.mcap -> Recording).

The writer lives in ``mcap_writer``, the reader and its damage handling in ``mcap_reader``, the
channel definitions (taken from the JSON Schemas of ``telemetry_schemas/``) in ``mcap_channels``.
"""

from __future__ import annotations

from .mcap_channels import (
    DBC_ATTACHMENT_NAME,
    METADATA_NAME,
    ChannelSpec,
    channel_specs,
    topic_of,
)
from .mcap_reader import read_mcap
from .mcap_writer import DEFAULT_CHUNK_SIZE, write_mcap

__all__ = [
    "DBC_ATTACHMENT_NAME",
    "DEFAULT_CHUNK_SIZE",
    "METADATA_NAME",
    "ChannelSpec",
    "channel_specs",
    "read_mcap",
    "topic_of",
    "write_mcap",
]
