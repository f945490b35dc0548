"""MCAP codec: exact round trip, and the file as other MCAP tools (Foxglove, mcap) see it."""

from __future__ import annotations

import json
from dataclasses import fields

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from sdanc_ground.telemetry.contract import WireRangeError
from sdanc_ground.telemetry.frames import (
    FRAME_TYPES,
    AccSample,
    AxialCommand,
    ClockCorrelation,
    Housekeeping,
    SpinThrusterState,
    SunPulse,
)
from sdanc_ground.telemetry.mcap_reader import read_mcap
from sdanc_ground.telemetry.mcap_writer import write_mcap
from telemetry_schemas import SCHEMA_VERSION, dbc_text, schema_path

UTC0 = 1_765_000_000_123_456_789  # ns since the Unix epoch


# ----------------------------------------------------------------------------- helpers


def schema_of(kind: str) -> dict:
    return json.loads(schema_path(kind).read_text())


def _field_strategy(prop: dict):
    if prop["type"] == "boolean":
        return st.booleans()
    lo, hi = prop["minimum"], prop["maximum"]
    if prop["type"] == "integer":
        return st.integers(lo, hi)
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False) | st.integers(
        int(lo * 1e6), int(hi * 1e6)
    ).map(lambda k: k * 1e-6)  # values on a fine grid, as the CAN scaling produces them


def frame_strategy(cls: type):
    props = schema_of(cls.KIND)["properties"]
    return st.builds(cls, **{f.name: _field_strategy(props[f.name]) for f in fields(cls)})


any_frame = st.one_of([frame_strategy(cls) for cls in FRAME_TYPES])
every_kind = st.tuples(*(frame_strategy(cls) for cls in FRAME_TYPES))


@st.composite
def streams(draw, max_size: int = 120):
    """Frames of every kind (one of each at least), in a random order."""
    frames = list(draw(every_kind)) + draw(st.lists(any_frame, max_size=max_size))
    return draw(st.permutations(frames))


def realistic_run(cycles: int, *, sclk0: int = 1_000) -> list:
    """A deterministic stream like a real run: acc + housekeeping every 50 ms, sun pulses,
    commands, spin thruster changes, a clock correlation at the start and every 1000 cycles."""
    frames: list = []
    for i in range(cycles):
        t = sclk0 + 50 * i
        if i % 1000 == 0:
            frames.append(ClockCorrelation(t, UTC0 + 50_000_000 * i))
        frames.append(AccSample(i % 256, t, (37 * i) % 1024, (91 * i) % 1024, True, i % 97 != 0))
        frames.append(
            Housekeeping(
                t,
                4.18879 - 1e-5 * (i % 5000),
                -0.00042 + 5e-7 * (i % 7),
                0.01 * ((i % 40) - 20) / 20,
                -0.002 + 1e-5 * (i % 13),
                0.001234,
                5.0 + 0.05 * (i % 3),
                1 + (i // 500) % 3,
                (2 * i) % 65536,
                (i // 30) % 65536,
            )
        )
        if i % 30 == 7:
            frames.append(SunPulse(t * 1000 + 321 + i % 700, 450 + i % 50))
        if i % 45 == 11:
            frames.append(AxialCommand(t + 3, 1 if i % 2 else -1, 80 + i % 40))
        if i % 400 == 200:
            frames.append(SpinThrusterState(t, (i // 400) % 2 == 0))
    return frames


def write(path, frames, **kw):
    kw.setdefault("metadata", {"scenario_name": "test", "scenario": 'name = "test"\n'})
    kw.setdefault("dbc_text", dbc_text())
    write_mcap(path, frames, **kw)
    return path


def check_against_schema(schema: dict, obj: dict) -> list[str]:
    """The subset of JSON Schema our schema files use: object, required, property types and
    ranges, additionalProperties false. Returns the violations."""
    errors = []
    if schema["type"] != "object" or not isinstance(obj, dict):
        return ["not an object"]
    for name in schema["required"]:
        if name not in obj:
            errors.append(f"missing {name}")
    for name, value in obj.items():
        prop = schema["properties"].get(name)
        if prop is None:
            if schema.get("additionalProperties", True) is False:
                errors.append(f"unexpected {name}")
            continue
        ok = {
            "integer": type(value) is int,
            "number": type(value) in (int, float),
            "boolean": type(value) is bool,
        }[prop["type"]]
        if not ok:
            errors.append(f"{name}: {type(value).__name__} is not {prop['type']}")
        elif prop["type"] != "boolean" and not prop["minimum"] <= value <= prop["maximum"]:
            errors.append(f"{name}: {value} out of [{prop['minimum']}, {prop['maximum']}]")
    return errors


# ----------------------------------------------------------------------------- round trip


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(frames=streams(), chunk=st.sampled_from([256, 4096]))
def test_mcap_round_trip_is_exact(tmp_path, frames, chunk):
    path = write(tmp_path / "rt.mcap", frames, chunk_size=chunk)
    rec = read_mcap(path)
    assert rec.frames == frames
    assert [type(f) for f in rec.frames] == [type(f) for f in frames]
    for got, want in zip(rec.frames, frames, strict=True):  # same Python types, not only ==
        assert [type(getattr(got, f.name)) for f in fields(got)] == [
            type(getattr(want, f.name)) for f in fields(want)
        ]
    assert rec.report.issues == []
    assert rec.report.frames_kept == len(frames)
    assert rec.format == "mcap"
    assert rec.metadata["schema_version"] == SCHEMA_VERSION
    # and the mcap library reads the same messages, each valid against its channel's schema
    with open(path, "rb") as f:
        messages = list(make_reader(f).iter_messages(log_time_order=False))
    assert len(messages) == len(frames)
    for (schema, channel, message), frame in zip(messages, frames, strict=True):
        assert channel.topic == f"/sdanc/{frame.KIND}"
        assert check_against_schema(json.loads(schema.data), json.loads(message.data)) == []


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    frames=st.lists(any_frame, min_size=1, max_size=60),
    times=st.lists(st.integers(0, 2**63), min_size=60, max_size=60),
)
def test_mcap_given_log_times_round_trip_made_monotonic_per_channel(tmp_path, frames, times):
    times = times[: len(frames)]
    rec = read_mcap(write(tmp_path / "lt.mcap", frames, log_times_ns=times, chunk_size=512))
    assert rec.frames == frames
    last: dict[str, int] = {}
    for frame, given_t, got_t in zip(frames, times, rec.log_times_ns, strict=True):
        expected = max(given_t, last.get(frame.KIND, 0))
        assert got_t == expected
        last[frame.KIND] = got_t


def test_mcap_realistic_run_round_trip_and_derived_log_times(tmp_path):
    frames = realistic_run(2500)
    rec = read_mcap(write(tmp_path / "run.mcap", frames, chunk_size=8192))
    assert rec.frames == frames
    assert rec.report.issues == []
    assert rec.report.frames_by_kind["acc_sample"] == 2500
    # log time = UTC of the correlation in force + SCLK elapsed since it
    for frame, t in zip(frames, rec.log_times_ns, strict=True):
        if isinstance(frame, AccSample):
            assert t == UTC0 + (frame.sclk_ms - 1_000) * 1_000_000
        if isinstance(frame, SunPulse):
            assert t == UTC0 + (frame.edge_us - 1_000_000) * 1_000


def test_mcap_log_times_without_clock_correlation_are_sclk(tmp_path):
    frames = [AccSample(1, 200, 3, 4, True, True), SunPulse(150_500, 300)]
    rec = read_mcap(write(tmp_path / "nocorr.mcap", frames))
    assert rec.log_times_ns == [200_000_000, 150_500_000]


def test_mcap_log_times_across_sclk_wrap(tmp_path):
    top = 2**32 - 100
    frames = [
        ClockCorrelation(top, UTC0),
        AccSample(0, top + 50, 0, 0, True, True),
        AccSample(1, 10, 0, 0, True, True),
    ]  # the 32-bit ms clock wrapped
    rec = read_mcap(write(tmp_path / "wrap.mcap", frames))
    assert rec.log_times_ns[1:] == [UTC0 + 50_000_000, UTC0 + 110_000_000]


def test_mcap_output_is_byte_identical_for_identical_input(tmp_path):
    frames = realistic_run(300)
    a = write(tmp_path / "a.mcap", frames, chunk_size=2048).read_bytes()
    b = write(tmp_path / "b.mcap", frames, chunk_size=2048).read_bytes()
    assert a == b


# ------------------------------------------------------------------ the file as others see it


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    frames = realistic_run(3000)
    path = tmp_path_factory.mktemp("mcap") / "run.mcap"
    write(
        path,
        frames,
        chunk_size=16384,
        metadata={
            "scenario_name": "nominal",
            "scenario": 'name = "nominal"\n',
            "software_version": "9.9.9",
        },
    )
    return path, frames


def test_mcap_library_reader_sees_channels_schemas_summary(run_file):
    path, frames = run_file
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        topics = {ch.topic: ch for ch in summary.channels.values()}
        assert set(topics) == {f"/sdanc/{cls.KIND}" for cls in FRAME_TYPES}
        for topic, channel in topics.items():
            assert channel.message_encoding == "json"
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "jsonschema"
            assert schema.name == "sdanc." + topic.removeprefix("/sdanc/")
            assert SCHEMA_VERSION in json.loads(schema.data)["$id"]
        stats = summary.statistics
        assert stats.message_count == len(frames)
        assert stats.chunk_count == len(summary.chunk_indexes) > 3
        assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        by_topic = {
            ch.topic: n
            for ch_id, n in stats.channel_message_counts.items()
            for ch in [summary.channels[ch_id]]
        }
        assert by_topic["/sdanc/acc_sample"] == 3000
        (meta,) = list(reader.iter_metadata())
        assert meta.name == "sdanc"
        assert meta.metadata["schema_version"] == SCHEMA_VERSION
        assert meta.metadata["software_version"] == "9.9.9"
        assert meta.metadata["scenario_name"] == "nominal"
        assert meta.metadata["scenario"] == 'name = "nominal"\n'
        (att,) = list(reader.iter_attachments())
        assert (att.name, att.media_type) == ("sdanc.dbc", "text/plain")
        assert att.data.decode() == dbc_text()
        # messages in stream order, the sequence field is the stream index, log time per channel
        # non-decreasing, and every message valid against its channel's schema
        last: dict[str, int] = {}
        n = 0
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert message.sequence == n
            assert message.publish_time == message.log_time >= last.get(channel.topic, 0)
            last[channel.topic] = message.log_time
            obj = json.loads(message.data)
            assert check_against_schema(json.loads(schema.data), obj) == []
            assert obj == {f.name: getattr(frames[n], f.name) for f in fields(frames[n])}
            n += 1
        assert n == len(frames)


def test_mcap_crcs_written_and_valid(run_file):
    path, _ = run_file
    from mcap.records import Chunk, DataEnd, Footer

    with open(path, "rb") as f:
        records = list(StreamReader(f, validate_crcs=True, emit_chunks=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert chunks and all(c.uncompressed_crc != 0 and c.compression == "zstd" for c in chunks)
    (data_end,) = [r for r in records if isinstance(r, DataEnd)]
    assert data_end.data_section_crc != 0
    (footer,) = [r for r in records if isinstance(r, Footer)]
    assert footer.summary_crc != 0


def test_mcap_schema_and_channels_outside_chunks(run_file):
    """Channel definitions sit in the data section before the first chunk (a damaged first
    chunk must not take them along)."""
    path, _ = run_file
    from mcap.records import Channel, Chunk, Schema

    with open(path, "rb") as f:
        kinds = [type(r) for r in StreamReader(f, emit_chunks=True).records]
    first_chunk = kinds.index(Chunk)
    assert kinds[:first_chunk].count(Schema) == len(FRAME_TYPES)
    assert kinds[:first_chunk].count(Channel) == len(FRAME_TYPES)


def test_mcap_floats_are_plain_json_numbers(tmp_path):
    hk = Housekeeping(5, 0.1 + 0.2, 1e-05, -2.5e-7, 2.62143, 0.0, 819.15, 3, 1, 2)
    path = write(tmp_path / "f.mcap", [hk])
    with open(path, "rb") as f:
        ((_, _, message),) = list(make_reader(f).iter_messages())
    text = message.data.decode()
    assert '"spin_rate_hat":0.30000000000000004' in text
    assert '"alpha_z_hat":1e-05' in text
    assert json.loads(text)["alpha_z_hat"] == 1e-05
    assert read_mcap(path).frames == [hk]


@pytest.mark.parametrize(
    "bad, error",
    [
        (Housekeeping(1, float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0), WireRangeError),
        (Housekeeping(1, float("inf"), 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0), WireRangeError),
        (Housekeeping(1, 25.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0), WireRangeError),
        (AccSample(1, 2, 4000, 0, True, True), WireRangeError),
        (AccSample(256, 2, 0, 0, True, True), WireRangeError),
        (AccSample(1, 2**32, 0, 0, True, True), WireRangeError),
        (AccSample(1, 2.5, 0, 0, True, True), TypeError),
        (AccSample(1, 2, 0, 0, 1, True), TypeError),
        ("not a frame", TypeError),
    ],
)
def test_mcap_writer_refuses_what_it_cannot_write(tmp_path, bad, error):
    with pytest.raises(error) as info:
        write(tmp_path / "bad.mcap", [AccSample(0, 0, 0, 0, True, True), bad])
    if error is WireRangeError:  # one line naming kind and field
        assert "\n" not in str(info.value) and f"{bad.KIND}." in str(info.value)


def test_mcap_writer_checks_metadata_and_log_times(tmp_path):
    frames = [AccSample(0, 0, 0, 0, True, True)]
    with pytest.raises(TypeError):
        write(tmp_path / "m.mcap", frames, metadata={"scenario": 3})
    with pytest.raises(ValueError):
        write(tmp_path / "m.mcap", frames, metadata={"schema_version": "0.1"})
    with pytest.raises(ValueError):
        write(tmp_path / "m.mcap", frames, log_times_ns=[1, 2])


def test_mcap_writer_accepts_numpy_scalars(tmp_path):
    np = pytest.importorskip("numpy")
    frame = Housekeeping(np.int64(7), np.float64(0.25), 0.0, 0.0, 0.0, 0.0, 0.0, 1, 2, 3)
    rec = read_mcap(write(tmp_path / "np.mcap", [frame]))
    assert rec.frames == [Housekeeping(7, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 1, 2, 3)]
    assert type(rec.frames[0].sclk_ms) is int and type(rec.frames[0].spin_rate_hat) is float


def _chunk_sizes(path) -> list[tuple[int, int]]:
    """(uncompressed size, size of its last message record) of each chunk, read by the mcap
    library's stream reader."""
    from mcap.records import Chunk
    from mcap.stream_reader import get_chunk_data_stream

    out = []
    with open(path, "rb") as f:
        for record in StreamReader(f, emit_chunks=True, validate_crcs=True).records:
            if isinstance(record, Chunk):
                stream, size = get_chunk_data_stream(record, validate_crc=True)
                data = stream.read(size)
                at, last = 0, 0
                while at < len(data):  # opcode u8, length u64, body
                    last = 9 + int.from_bytes(data[at + 1:at + 9], "little")
                    at += last
                out.append((record.uncompressed_size, last))
    return out


@pytest.mark.parametrize("chunk", [1, 300, 2048, 1 << 20])
def test_mcap_chunk_closes_after_the_message_that_fills_it(tmp_path, chunk):
    """A chunk holds at least ``chunk_size`` bytes of records, and would hold fewer without its
    last message (the last chunk of the file: whatever is left)."""
    frames = realistic_run(600)
    path = write(tmp_path / "c.mcap", frames, chunk_size=chunk)
    sizes = _chunk_sizes(path)
    for size, last in sizes[:-1]:
        assert size >= chunk > size - last
    assert sizes[-1][0] - sizes[-1][1] < chunk
    assert len(read_mcap(path).frames) == len(frames)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert len(summary.chunk_indexes) == len(sizes)
    assert sum(summary.statistics.channel_message_counts.values()) == len(frames)


def test_mcap_log_times_at_the_ends_of_u64(tmp_path):
    """Log times below 0 are raised to the channel's previous one (0 at first); the largest
    u64 is kept; one past it is refused with a one-line error, and nothing is written."""
    frames = [AccSample(i, i, 0, 0, True, True) for i in range(4)] + [SunPulse(10, 5)]
    times = [-5, 2**64 - 1, -1, 7, -3]
    rec = read_mcap(write(tmp_path / "ends.mcap", frames, log_times_ns=times, chunk_size=64))
    assert rec.log_times_ns == [0, 2**64 - 1, 2**64 - 1, 2**64 - 1, 0]
    with pytest.raises(ValueError, match=f"log time {2**64} does not fit"):
        write(tmp_path / "over.mcap", frames, log_times_ns=[0, 1, 2**64, 3, 4])
    assert not (tmp_path / "over.mcap").exists()
