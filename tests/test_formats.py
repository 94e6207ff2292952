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


KALIBR_TWO = """cam0:
  camera_model: pinhole
  intrinsics: [461.629, 460.152, 362.680, 246.049]
  distortion_model: radtan
  distortion_coeffs: [-0.27695497, 0.06712482, 0.00087538, 0.00011556]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
cam1:
  T_cn_cnm1:
  - [0.9999, 0.0017, -0.0134, -0.1100]
  - [-0.0017, 0.9999, -0.0010, 0.0004]
  - [0.0134, 0.0010, 0.9999, -0.0008]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  intrinsics: [380.0, 381.0, 320.5, 240.5]
  distortion_model: equidistant
  distortion_coeffs: [0.01, -0.002, 0.0003, -0.0001]
  resolution: [640, 480]
"""

MRCAL_OPENCV8 = """# generated on 2024-01-01 with mrcal
{
    'lensmodel':  'LENSMODEL_OPENCV8',
    # intrinsics are fx,fy,cx,cy,distortion0,distortion1,....
    'intrinsics': [ 1800.5, 1801.25, 1919.5, 1079.5, 0.12, -0.05, 1e-4, -2e-4, 0.01, 0.4, -0.02, 0.005,],
    'valid_intrinsics_region': [ [ 0, 0 ], [ 3839, 0 ], [ 3839, 2159 ], [ 0, 2159 ], [ 0, 0 ] ],
    'extrinsics': [ 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,],
    'imagersize': [ 3840, 2160 ],
}
"""


def test_kalibr_two_cameras(tmp_path):
    from calibkit.camera import CameraModel, load_camera, save_camera

    p = tmp_path / "camchain.yaml"
    p.write_text(KALIBR_TWO)
    with pytest.raises(InputError, match=r"2 cameras \(cam0, cam1\); choose one"):
        load_camera(p)
    c0 = load_camera_name(p, "cam0")
    assert (
        c0.model == "plumb_bob" and c0.dist[4] == 0 and c0.size == (752, 480) and c0.fx == 461.629
    )
    c1 = load_camera_name(p, "cam1")
    assert c1.model == "fisheye" and c1.dist[0] == 0.01
    # Round trip through calibkit's Kalibr writer.
    save_camera(tmp_path / "k1.yaml", c1, fmt="kalibr")
    assert load_camera(tmp_path / "k1.yaml").allclose(c1)
    # Lossy conversions refuse with the reason.
    rational = CameraModel(
        K=c0.K, dist=[0.1, 0, 0, 0, 0, 0.2, 0, 0], model="rational", width=752, height=480
    )
    with pytest.raises(InputError, match="no 8-coefficient rational"):
        save_camera(tmp_path / "r.yaml", rational, fmt="kalibr")
    with pytest.raises(InputError, match="radtan has no k3"):
        save_camera(tmp_path / "r.yaml", c0.with_(dist=[0.1, 0, 0, 0, 0.02]), fmt="kalibr")
    assert not (tmp_path / "r.yaml").exists()


def load_camera_name(path, name):
    from calibkit.camera import load_camera_document

    return load_camera_document(path, camera_name=name)[0]


def test_mrcal_cameramodel(tmp_path):
    from calibkit.camera import load_camera, save_camera

    p = tmp_path / "cam.cameramodel"
    p.write_text(MRCAL_OPENCV8)
    c = load_camera(p)
    assert c.model == "rational" and c.size == (3840, 2160) and c.fy == 1801.25 and c.dist[5] == 0.4
    save_camera(tmp_path / "back.cameramodel", c)
    assert load_camera(tmp_path / "back.cameramodel").allclose(c)
    (tmp_path / "bad.cameramodel").write_text(
        "{'lensmodel': 'LENSMODEL_SPLINED_STEREOGRAPHIC_order=3', 'intrinsics': [1, 2]}"
    )
    with pytest.raises(InputError, match="not supported"):
        load_camera(tmp_path / "bad.cameramodel")


def test_cli_convert_kalibr_and_mrcal(tmp_path):
    from calibkit.camera import load_camera

    (tmp_path / "camchain.yaml").write_text(KALIBR_TWO)
    code, _, err = run_cli("convert", str(tmp_path / "camchain.yaml"), str(tmp_path / "c.yaml"))
    assert code == 2 and "choose one with --camera-name" in err
    code, _, err = run_cli(
        "convert",
        str(tmp_path / "camchain.yaml"),
        str(tmp_path / "c.cameramodel"),
        "--camera-name",
        "cam0",
    )
    assert code == 0, err
    assert load_camera(tmp_path / "c.cameramodel").fx == pytest.approx(461.629)
    code, _, err = run_cli(
        "convert",
        str(tmp_path / "camchain.yaml"),
        str(tmp_path / "f.cameramodel"),
        "--camera-name",
        "cam1",
    )
    assert code == 2 and "fisheye" in err and not (tmp_path / "f.cameramodel").exists()
