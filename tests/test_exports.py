"""Exports are safe to run: hostile frame names are refused, and every emitter quotes in its
own language (shell, Python, XML, YAML), so the text parses back to exactly what was meant."""

from __future__ import annotations

import ast
import shlex
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml

from calibkit.errors import InputError
from calibkit.exports import EXPORT_FORMATS, check_frame_name, export_transform, parse_export
from calibkit.geometry import make_transform, matrix_from_rotvec

HOSTILE = [
    "$(touch PWNED)",
    "`touch PWNED`",
    "cam; touch PWNED",
    "x', __import__('os').system('touch PWNED'), 'y",
    'cam"/><link name="evil"/><x a="',
    "cam\nevil_key: 1",
    "camera frame",
    "",
    "0cam",
    "cam/",
    "/cam",
    "ns//cam",
    "c" * 300,
    "caméra",
]
VALID = ["tool0", "camera_color_optical_frame", "ns/cam_link", "_private", "robot1/tool0"]


@pytest.mark.parametrize("fmt", EXPORT_FORMATS)
@pytest.mark.parametrize("name", HOSTILE)
def test_hostile_frame_names_are_refused(fmt: str, name: str, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match="frame name|is empty"):
        export_transform(np.eye(4), fmt, parent="tool0", child=name)
    with pytest.raises(InputError, match="frame name|is empty"):
        export_transform(np.eye(4), fmt, parent=name, child="cam")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("bad", [None, 3, ["a", "b"], {"a": 1}])
def test_frame_name_must_be_a_string(bad) -> None:
    with pytest.raises(InputError, match="must be a string"):
        check_frame_name(bad)


def _T() -> np.ndarray:
    return make_transform(matrix_from_rotvec([0.3, -0.2, 1.1]), [0.045, -0.032, 0.061])


@pytest.mark.parametrize("parent", VALID)
def test_each_emitter_parses_back_in_its_own_language(parent: str) -> None:
    child = "cam/optical_frame"
    T = _T()
    line = export_transform(T, "ros2-static", parent=parent, child=child)
    tokens = shlex.split(line)
    assert tokens[:4] == ["ros2", "run", "tf2_ros", "static_transform_publisher"]
    assert tokens[tokens.index("--frame-id") + 1] == parent
    assert len(tokens) == 4 + 2 * 9

    launch = export_transform(T, "ros2-launch", parent=parent, child=child)
    tree = ast.parse(launch)  # valid Python, and its arguments are plain string literals
    args = next(
        k.value for k in ast.walk(tree) if isinstance(k, ast.keyword) and k.arg == "arguments"
    )
    values = ast.literal_eval(args)
    assert values[values.index("--child-frame-id") + 1] == child

    joint = ET.fromstring(export_transform(T, "urdf-joint", parent=parent, child=child))
    assert joint.tag == "joint" and joint.get("type") == "fixed"
    assert [e.tag for e in joint] == ["parent", "child", "origin"]
    assert joint.find("parent").get("link") == parent  # type: ignore[union-attr]

    doc = yaml.safe_load(export_transform(T, "moveit-yaml", parent=parent, child=child))
    assert set(doc) == {"frame_id", "child_frame_id", "translation", "rotation"}
    assert doc["frame_id"] == parent

    # MoveIt Calibration GUI's launch file: positional x y z qx qy qz qw frame child
    launch = ET.fromstring(export_transform(T, "moveit", parent=parent, child=child))
    node = launch.find("node")
    assert launch.tag == "launch" and node is not None
    assert node.get("pkg") == "tf2_ros" and node.get("type") == "static_transform_publisher"
    a = str(node.get("args")).split()
    assert len(a) == 9 and a[7:] == [parent, child]
    np.testing.assert_allclose([float(v) for v in a[:3]], T[:3, 3], atol=1e-15)

    for fmt in EXPORT_FORMATS:
        back, p, c = parse_export(export_transform(T, fmt, parent=parent, child=child), fmt)
        assert (p, c) == (parent, child)
        np.testing.assert_allclose(back, T, atol=1e-12)


def test_reading_a_launch_file_never_runs_it(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    evil = (
        "from launch_ros.actions import Node\n"
        "Node(arguments=[__import__('os').system('touch PWNED'), '--x', '0'])\n"
    )
    with pytest.raises(InputError, match="literals"):
        parse_export(evil, "ros2-launch")
    assert not (tmp_path / "PWNED").exists()
