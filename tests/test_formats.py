"""Transform exports round-trip; ViSP pose vectors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_cli

from calibkit.errors import InputError
from calibkit.formats import EXPORT_FORMATS, export_transform, parse_export, read_visp_pose_vector
from calibkit.geometry import make_transform, matrix_from_rotvec


@pytest.mark.parametrize("fmt", EXPORT_FORMATS)
def test_exports_round_trip(fmt, rng):
    for _ in range(20):
        T = make_transform(matrix_from_rotvec(rng.uniform(-3, 3, 3)), rng.uniform(-1, 1, 3))
        text = export_transform(T, fmt, parent="tool0", child="camera_color_optical_frame")
        back, parent, child = parse_export(text, fmt)
        assert (parent, child) == ("tool0", "camera_color_optical_frame")
        assert np.abs(back - T).max() <= 1e-9


def test_export_rejects_non_rigid():
    T = np.eye(4)
    T[0, 0] = 1.1
    with pytest.raises(InputError, match="not rigid"):
        export_transform(T, "moveit", parent="a", child="b")
    with pytest.raises(InputError, match="unknown export format"):
        export_transform(np.eye(4), "tf1", parent="a", child="b")


def test_cli_export(tmp_path):
    run_cli(
        "--quiet",
        "synth",
        "handeye",
        "--setup",
        "eye-in-hand",
        "--out",
        str(tmp_path / "d"),
        "--stations",
        "8",
    )
    run_cli(
        "--quiet",
        "handeye",
        "--setup",
        "eye-in-hand",
        "--robot-poses",
        str(tmp_path / "d" / "robot_poses.csv"),
        "--target-poses",
        str(tmp_path / "d" / "target_poses.csv"),
        "-o",
        str(tmp_path / "he.yaml"),
    )
    from calibkit.io import read_yaml

    X = np.array(read_yaml(tmp_path / "he.yaml")["T_ee_cam"]["matrix"])
    code, out, err = run_cli(
        "export", str(tmp_path / "he.yaml"), "--to", "urdf-joint", "--parent", "tool0"
    )
    assert code == 0, err
    T, parent, child = parse_export(out, "urdf-joint")
    assert (parent, child) == ("tool0", "cam") and np.abs(T - X).max() <= 1e-9
    code, _, err = run_cli(
        "export",
        str(tmp_path / "he.yaml"),
        "--to",
        "ros2-launch",
        "-o",
        str(tmp_path / "tf.launch.py"),
    )
    assert (
        code == 0
        and np.abs(
            parse_export((tmp_path / "tf.launch.py").read_text(), "ros2-launch")[0] - X
        ).max()
        <= 1e-9
    )
    code, out, _ = run_cli("export", str(tmp_path / "he.yaml"), "--to", "moveit", "--fixed")
    assert "frame_id: base" in out and "child_frame_id: target" in out
    (tmp_path / "cam.yaml").write_text("kind: camera\n")
    code, _, err = run_cli("export", str(tmp_path / "cam.yaml"), "--to", "moveit")
    assert code == 2 and "not a calibkit hand-eye result" in err


def test_visp_pose_vector(tmp_path, shared_datasets):
    T = read_visp_pose_vector(
        shared_datasets / "visp_handeye_franka" / "data-eye-in-hand" / "franka_pose_rPe_1.yaml"
    )
    assert np.allclose(T[:3, 3], [0.335091, -0.0321497, 0.30857])
    from calibkit.geometry import matrix_from_rotvec

    # θu = (-3.01226, 0.0236777, -0.451343): the rotation is exactly that rotation vector's.
    assert np.allclose(T[:3, :3], matrix_from_rotvec([-3.01226, 0.0236777, -0.451343]), atol=1e-12)
    p = tmp_path / "bad.yaml"
    p.write_text("rows: 6\ncols: 1\ndata: [[1], [2], [3]]\n")
    with pytest.raises(InputError, match="6 values"):
        read_visp_pose_vector(p)
