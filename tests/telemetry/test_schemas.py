"""One wire contract (DESIGN.md principle 2): the JSON Schemas of the MCAP channels, the DBC and
the frame dataclasses describe the same fields, with the same types, ranges and units.

A signal added to the DBC and not to a schema (or the other way round), a range or unit changed
on one side only, or a frame field without a signal, fails here.
"""

from __future__ import annotations

import json
from dataclasses import fields

import pytest

from sdanc_ground.telemetry.frames import FRAME_TYPES
from sdanc_ground.telemetry.mcap_channels import channel_specs
from telemetry_schemas import (
    SCHEMA_DIR,
    SCHEMA_VERSION,
    load_dbc,
    message_kind,
    schema_path,
    signal_field,
)

CAN_ONLY_KINDS = {"schema_version"}  # the SchemaVersion message that opens every CAN log
KINDS = [cls.KIND for cls in FRAME_TYPES]
PY_OF_JSON = {"integer": "int", "number": "float", "boolean": "bool"}


def load(kind: str) -> dict:
    return json.loads(schema_path(kind).read_text(encoding="utf-8"))


def dbc_fields(kind: str) -> dict[str, dict]:
    """The frame fields the DBC carries for ``kind``: parts summed, keys left out."""
    out: dict[str, dict] = {}
    for message in load_dbc().messages:
        if message_kind(message) != kind:
            continue
        for sig in message.signals:
            name, role = signal_field(sig.name)
            if role == "key":
                continue
            d = out.setdefault(name, {"min": 0, "max": 0, "units": set(), "signals": []})
            d["min"] += sig.minimum
            d["max"] += sig.maximum
            d["units"].add(sig.unit or "")
            d["signals"].append(sig)
    return out


def dbc_json_type(signals) -> str:
    if len(signals) == 1:
        sig = signals[0]
        if sig.length == 1 and not sig.is_signed and (sig.minimum, sig.maximum) == (0, 1):
            return "boolean"
    if all(float(s.scale).is_integer() and float(s.offset).is_integer() for s in signals):
        return "integer"
    return "number"


def test_schema_files_are_exactly_the_frame_kinds():
    files = {p.name.removesuffix(".schema.json") for p in SCHEMA_DIR.glob("*.schema.json")}
    assert files == set(KINDS)


def test_dbc_frame_kinds_are_exactly_the_frame_kinds():
    kinds = {message_kind(m) for m in load_dbc().messages} - CAN_ONLY_KINDS
    assert kinds == set(KINDS)


@pytest.mark.parametrize("cls", FRAME_TYPES, ids=KINDS)
def test_schema_matches_frame_dataclass(cls):
    schema = load(cls.KIND)
    assert schema["type"] == "object"
    assert schema["additionalProperties"] is False
    names = [f.name for f in fields(cls)]
    assert list(schema["properties"]) == names  # same fields, same order (the JSON key order)
    assert schema["required"] == names
    for f in fields(cls):
        assert PY_OF_JSON[schema["properties"][f.name]["type"]] == f.type, f.name


@pytest.mark.parametrize("kind", KINDS)
def test_schema_matches_dbc_names_types_ranges_units(kind):
    props = load(kind)["properties"]
    dbc = dbc_fields(kind)
    assert set(props) == set(dbc), "schema and DBC carry different fields"
    for name, prop in props.items():
        d = dbc[name]
        assert prop["type"] == dbc_json_type(d["signals"]), name
        assert len(d["units"]) == 1, f"{name}: the DBC parts disagree on the unit"
        assert prop["unit"] == next(iter(d["units"])), name
        if prop["type"] == "boolean":
            assert "minimum" not in prop and "maximum" not in prop
        else:
            assert prop["minimum"] == pytest.approx(d["min"], rel=0, abs=1e-12), name
            assert prop["maximum"] == pytest.approx(d["max"], rel=0, abs=1e-12), name
            if prop["type"] == "integer":
                assert (prop["minimum"], prop["maximum"]) == (int(d["min"]), int(d["max"]))
        assert prop.get("description"), f"{name}: no description"


@pytest.mark.parametrize("kind", KINDS)
def test_schema_carries_the_contract_version(kind):
    schema = load(kind)
    assert schema["$id"] == f"urn:sdanc-ground:telemetry:{SCHEMA_VERSION}:{kind}"
    assert schema["title"] == f"sdanc.{kind} {SCHEMA_VERSION}"
    assert schema["$schema"].startswith("http://json-schema.org/")


def test_schema_version_matches_the_dbc():
    assert load_dbc().dbc.attributes["SchemaVersion"].value == SCHEMA_VERSION


def test_channel_specs_follow_the_schema_files():
    specs = channel_specs()
    assert [s.kind for s in specs] == KINDS
    for spec in specs:
        assert spec.topic == f"/sdanc/{spec.kind}"
        assert spec.schema_data == schema_path(spec.kind).read_bytes()
        assert spec.fields == tuple(load(spec.kind)["properties"])
