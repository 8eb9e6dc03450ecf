"""Every JSON message of a capture is valid against its channel's schema (jsonschema, an independent
validator), the schemas type every field, and the device log is there again as foxglove.Log."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

from hilstation.log import layout
from hilstation.log.reader import load_capture
from hilstation.log.schemas import EVENT_FIELDS, FOXGLOVE_LOG_TOPIC
from hilstation.protocol.messages import Status
from tests.conftest import hilstation

# accelerated captures with every fault, checked message by message: made once, on one worker
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("schemas")]


@pytest.fixture(scope="module")
def faulty(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three minutes of a board with bit errors, an unplug and a reset: gaps, an outage, a restart, logs."""
    out = tmp_path_factory.mktemp("faulty") / "faulty.mcap"
    port = "sim://?profile=paper&seed=3&speed=max&flash=none&corrupt=2e-5&disconnect=60:5&reset=120"
    proc = hilstation(
        "capture", "--port", port, "--duration", "3m", "--out", str(out), "--quiet", "--reconnect-timeout", "30s"
    )
    assert proc.returncode == 0, proc.stderr
    return out


def test_every_json_message_is_valid_against_its_channels_schema(faulty: Path) -> None:
    seen: dict[str, int] = {}
    kinds: set[str] = set()
    with faulty.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding != "json":
                continue
            assert schema is not None and schema.encoding == "jsonschema"
            spec = json.loads(schema.data)
            jsonschema.Draft202012Validator.check_schema(spec)
            record = json.loads(message.data)
            jsonschema.validate(record, spec, cls=jsonschema.Draft202012Validator)
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
            if channel.topic == layout.EVENT_TOPIC:
                kinds.add(record["kind"])
    assert seen[layout.STATUS_TOPIC] > 100 and seen[layout.LOG_TOPIC] >= 1
    assert seen[FOXGLOVE_LOG_TOPIC] == seen[layout.LOG_TOPIC]
    assert {"capture_start", "capture_stop", "gap", "device_restart", "outage_start", "outage_end"} <= kinds


def test_the_schemas_type_every_field_and_refuse_wrong_ones(faulty: Path) -> None:
    with faulty.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    by_topic = {
        c.topic: json.loads(summary.schemas[c.schema_id].data)
        for c in summary.channels.values()
        if c.message_encoding == "json"
    }
    status = by_topic[layout.STATUS_TOPIC]
    assert set(status["properties"]) == {f.name for f in Status.FIELDS} | {"host_time_ns"}
    assert all("type" in p for p in status["properties"].values())
    good = dict.fromkeys(status["required"], 0)
    jsonschema.validate(good, status)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(good | {"uptime_ms": "soon"}, status)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(good | {"status_flags": 300}, status)  # a u8
    event = by_topic[layout.EVENT_TOPIC]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"kind": "gap", "lost": "many", "host_time_ns": 1}, event)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"kind": "no_such_kind", "host_time_ns": 1}, event)
    assert set(EVENT_FIELDS) >= {"gap", "outage_end"}
    log = by_topic[FOXGLOVE_LOG_TOPIC]
    assert log["title"] == "foxglove.Log"
    jsonschema.validate(
        {"timestamp": {"sec": 1, "nsec": 2}, "level": 2, "message": "boot", "name": "board", "file": "", "line": 0}, log
    )
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"timestamp": {"sec": 1, "nsec": 2}, "level": 9, "message": "x"}, log)


def test_a_capture_on_the_device_clock_spans_its_device_time(tmp_path: Path) -> None:
    """--log-time device: an accelerated capture's MCAP timeline is the device's two minutes, not the few
    seconds it took; load_capture still gives the receive times (kept in publish_time) and the same samples."""
    port = "sim://?profile=paper&seed=5&speed=max&flash=none"
    runs = {}
    for mode in ("host", "device"):
        out = tmp_path / f"{mode}.mcap"
        proc = hilstation(
            "capture", "--port", port, "--duration", "2m", "--out", str(out), "--quiet", "--log-time", mode
        )
        assert proc.returncode == 0, proc.stderr
        runs[mode] = out
    with runs["device"].open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        span_s = (summary.statistics.message_end_time - summary.statistics.message_start_time) / 1e9
        log_times = [
            m.log_time for _, c, m in reader.iter_messages(log_time_order=False) if c.topic == layout.SAMPLE_TOPIC
        ]
    assert 119.9 < span_s < 121  # the device's two minutes (JSON messages are logged at their sample's time)
    assert set(np.diff(log_times).tolist()) == {10_000_000}
    host, device = (load_capture(runs[m]) for m in ("host", "device"))
    assert (
        device.meta(layout.META_CAPTURE)["log_time"] == "device"
        and host.meta(layout.META_CAPTURE)["log_time"] == "host"
    )
    np.testing.assert_array_equal(device.samples["gyro_raw_lsb"], host.samples["gyro_raw_lsb"])
    wall_s = (device.host_time_ns[-1] - device.host_time_ns[0]) / 1e9
    assert wall_s < 60  # receive times: an accelerated board sends two minutes in seconds
    np.testing.assert_array_equal(np.diff(device.host_time_ns) >= 0, True)
