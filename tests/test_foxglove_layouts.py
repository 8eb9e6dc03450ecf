"""The Foxglove layouts in docs/foxglove: every panel placed and configured, every plotted path a field that
the capture (or the converted bag) has, and the user script's scales the reference board's."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from rosbags.typesys import Stores, get_typestore

from hilstation.bench.convert import ConvertRequest
from hilstation.log import layout
from hilstation.log.importers import PRESETS
from hilstation.log.schemas import FOXGLOVE_LOG_TOPIC

DOCS = Path(__file__).resolve().parents[1] / "docs" / "foxglove"


def _panels(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _panels(node["first"]) + _panels(node["second"])


def _paths(config: dict[str, Any]) -> list[str]:
    return [p["value"] for panel in config["configById"].values() for p in panel.get("paths", [])]


@pytest.mark.parametrize("name", ["hilstation-capture.json", "imu-bag.json"])
def test_every_panel_is_placed_and_configured(name: str) -> None:
    config = json.loads((DOCS / name).read_text())
    assert sorted(_panels(config["layout"])) == sorted(config["configById"])
    assert all(p["value"].startswith("/") for panel in config["configById"].values() for p in panel.get("paths", []))


def test_the_capture_layout_plots_fields_the_capture_has() -> None:
    config = json.loads((DOCS / "hilstation-capture.json").read_text())
    (script,) = config["userNodes"].values()
    source = script["sourceCode"]
    output = re.search(r'export const output = "([^"]+)"', source)
    inputs = re.search(r"export const inputs = \[\"([^\"]+)\"\]", source)
    assert output and inputs and inputs.group(1) == layout.SAMPLE_TOPIC
    sample_fields = set(re.findall(r"^\S+\s+(\w+)", layout.SAMPLE_SCHEMA, re.M))
    for field in re.findall(r"m\.(\w+)", source):
        assert field in sample_fields, field
    made = set(re.findall(r"(\w+): ", source.split("type Output =")[1].split("}")[0]))
    for path in _paths(config):
        topic, _, field = path.partition(".")
        if topic == output.group(1):
            assert field.split("[")[0] in made, path
        else:
            assert topic == layout.SAMPLE_TOPIC and field in sample_fields, path
    preset = PRESETS["itg3200-adxl345"]
    assert f"GYRO_LSB_PER_DPS = {preset.gyro_lsb_per_dps}" in source
    assert f"ACCEL_LSB_PER_G = {preset.accel_lsb_per_g}" in source
    log = config["configById"]["RosOut!log"]
    assert log["topicToRender"] == FOXGLOVE_LOG_TOPIC


def test_the_bag_layout_plots_what_convert_writes() -> None:
    config = json.loads((DOCS / "imu-bag.json").read_text())
    defaults = ConvertRequest(Path("c.mcap"), "ros2", Path("o"))
    types = get_typestore(Stores.ROS2_HUMBLE).types
    fields = {
        defaults.topic: types["sensor_msgs/msg/Imu"].__dataclass_fields__,
        defaults.temp_topic: types["sensor_msgs/msg/Temperature"].__dataclass_fields__,
    }
    for path in _paths(config):
        topic, _, rest = path.partition(".")
        assert topic in fields, path
        assert rest.split(".")[0] in fields[topic], path
