"""Transform exports round-trip; ViSP pose vectors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli

from calibkit.camera import load_camera_document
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
    code, out, _ = run_cli("export", str(tmp_path / "he.yaml"), "--to", "moveit-yaml", "--fixed")
    assert "frame_id: base" in out and "child_frame_id: target" in out
    code, out, _ = run_cli("export", str(tmp_path / "he.yaml"), "--to", "moveit", "--fixed")
    assert "static_transform_publisher" in out and ' base target"' in out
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


# --------------------------------------------------------------------------- ViSP camera XML, trajectories

VISP_TWO = """<?xml version="1.0"?>
<root>
  <camera><name>left</name><image_width>640</image_width><image_height>480</image_height>
    <model><type>perspectiveProjWithoutDistortion</type><px>600</px><py>601</py><u0>320</u0><v0>240</v0></model>
    <model><type>perspectiveProjWithDistortion</type><px>602.5</px><py>603.5</py><u0>321</u0><v0>239</v0><kud>-0.08</kud><kdu>0.083</kdu></model>
  </camera>
  <camera><name>right</name><image_width>640</image_width><image_height>480</image_height>
    <model><type>perspectiveProjWithoutDistortion</type><px>610</px><py>611</py><u0>322</u0><v0>241</v0></model>
  </camera>
</root>
"""


def test_visp_camera_xml_shared(shared_datasets):
    from calibkit.camera import load_camera

    cam = load_camera(
        shared_datasets / "visp_handeye_franka" / "data-eye-in-hand" / "franka_camera.xml"
    )
    assert (cam.width, cam.height) == (640, 480)
    np.testing.assert_allclose(
        [cam.fx, cam.fy, cam.cx, cam.cy],
        [607.5931396484375, 607.574951171875, 323.46282958984375, 243.25529479980469],
    )
    assert np.all(cam.dist == 0)


def test_visp_camera_xml_models_and_round_trip(tmp_path):
    from calibkit.camera import CameraModel, load_camera, save_camera

    f = tmp_path / "two.xml"
    f.write_text(VISP_TWO)
    code, _, err = run_cli("convert", str(f), str(tmp_path / "a.yaml"))
    assert_one_line_error(code, err, "2 cameras", "left, right", "--camera-name")
    left = load_camera_document(f, camera_name="left")[0]
    assert (
        left.fx == 602.5 and left.dist[0] == -0.08 and np.all(left.dist[1:] == 0)
    )  # with-distortion model preferred
    right = load_camera_document(f, camera_name="right")[0]
    assert right.fx == 610 and np.all(right.dist == 0)
    save_camera(tmp_path / "back.xml", left, fmt="visp")
    back = load_camera(tmp_path / "back.xml")
    np.testing.assert_allclose(back.K, left.K, atol=1e-12)
    np.testing.assert_allclose(back.dist, left.dist, atol=1e-15)
    # kdu: ViSP's distorted->undistorted approximation, fitted; close to -kud for a small kud
    text = (tmp_path / "back.xml").read_text()
    kdu = float(text.split("<kdu>")[1].split("<")[0])
    assert 0.07 < kdu < 0.095
    # lossy: k2 cannot be written
    rich = CameraModel(
        K=left.K, dist=np.array([-0.1, 0.02, 0, 0, 0]), model="plumb_bob", width=640, height=480
    )
    with pytest.raises(InputError, match="one radial term"):
        save_camera(tmp_path / "x.xml", rich, fmt="visp")
    assert not (tmp_path / "x.xml").exists()


@pytest.mark.parametrize("fmt", ["tum", "kitti", "matrix4x4"])
def test_trajectory_round_trips(tmp_path, rng, fmt):
    from calibkit.formats import read_pose_file, write_pose_file
    from calibkit.geometry import transform_from_rotvec
    from calibkit.io import PoseTable

    T = np.array([transform_from_rotvec(rng.normal(size=3), rng.normal(size=3)) for _ in range(7)])
    tab = PoseTable(T, tuple(f"{1700000000 + 0.033 * k:.6f}" for k in range(7)))
    write_pose_file(tmp_path / "t.txt", tab, fmt)
    back = read_pose_file(tmp_path / "t.txt", fmt)
    np.testing.assert_allclose(back.T, T, atol=1e-9)
    if fmt == "tum":
        assert back.ids == tab.ids
    # through the CLI and the calibkit CSV, both ways
    code, _, err = run_cli(
        "convert", str(tmp_path / "t.txt"), str(tmp_path / "t.csv"), "--from", fmt
    )
    assert code == 0, err
    code, _, err = run_cli("convert", str(tmp_path / "t.csv"), str(tmp_path / "u.txt"), "--to", fmt)
    assert code == 0, err
    np.testing.assert_allclose(read_pose_file(tmp_path / "u.txt", fmt).T, T, atol=1e-9)


def test_visp_pose_vector_writer(tmp_path, shared_datasets):
    from calibkit.formats import read_pose_file, write_pose_file

    src = shared_datasets / "visp_handeye_franka" / "data-eye-in-hand" / "franka_pose_rPe_3.yaml"
    tab = read_pose_file(src, "visp-pose")
    write_pose_file(tmp_path / "p.yaml", tab, "visp-pose")
    np.testing.assert_allclose(read_visp_pose_vector(tmp_path / "p.yaml"), tab.T[0], atol=1e-12)
    assert "np.float64" not in (tmp_path / "p.yaml").read_text()
    code, _, err = run_cli("convert", str(src), str(tmp_path / "p.csv"))
    assert code == 0, err


def test_moveit_and_camodocal_files(shared_datasets, tmp_path):
    import json

    import cv2

    from calibkit.formats import read_pose_file

    mv = shared_datasets / "moveit_calibration_handeye" / "pose_samples.json"
    raw = np.array(json.loads(mv.read_text()))
    for part, k in (("robot", 0), ("target", 1)):
        tab = read_pose_file(mv, "moveit-samples", part=part)
        np.testing.assert_allclose(tab.T, raw[:, k], atol=1e-12)
    code, _, err = run_cli("convert", str(mv), str(tmp_path / "m.csv"))
    assert_one_line_error(code, err, "--part robot", "--part target")
    cd = shared_datasets / "camodocal_handeye_pairs" / "TransformPairsInput.yml"
    t2 = read_pose_file(cd, "camodocal", part="T2")
    fs = cv2.FileStorage(str(cd), cv2.FILE_STORAGE_READ)
    np.testing.assert_allclose(t2.T[5], fs.getNode("T2_5").mat(), atol=1e-12)
    assert len(t2) == int(fs.getNode("frameCount").real())
    fs.release()
    code, _, err = run_cli("convert", str(cd), str(tmp_path / "c.csv"), "--part", "T1")
    assert code == 0, err


def test_opencv_shared_files_read(shared_datasets):
    """The OpenCV sample intrinsics (FileStorage YAML) read with their published values;
    the stereo image list (XML) is not a camera and says so."""
    from calibkit.camera import load_camera

    d = shared_datasets / "opencv_chessboard_left_right"
    cam = load_camera(d / "left_intrinsics.yml")
    assert cam.fx == pytest.approx(535.91573396163199) and cam.cy == pytest.approx(
        235.57082909788173
    )
    assert cam.dist[4] == pytest.approx(0.23839153080878486)
    code, _, err = run_cli("convert", str(d / "stereo_calib.xml"), "/tmp/never.yaml")
    assert code == 2 and "Traceback" not in err


def test_pose_files_bad_input(tmp_path):
    from calibkit.formats import read_pose_file

    f = tmp_path / "k.txt"
    f.write_text("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n")  # truncated second line
    with pytest.raises(InputError, match="line 2: KITTI poses have 12 numbers"):
        read_pose_file(f, "kitti")
    code, _, err = run_cli("convert", str(f), str(tmp_path / "k.csv"))
    assert_one_line_error(code, err, "TUM, KITTI or 4x4", "--from")
    code, _, err = run_cli("convert", str(f), str(tmp_path / "k.csv"), "--from", "bogus")
    assert code == 2 and "Traceback" not in err
    g = tmp_path / "m.txt"
    g.write_text("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n")
    with pytest.raises(InputError, match="last row"):
        read_pose_file(g, "matrix4x4")


_EXT = {
    "ros": ".yaml",
    "opencv": ".xml",
    "json": ".json",
    "realsense": ".json",
    "kalibr": ".yaml",
    "mrcal": ".cameramodel",
    "visp": ".xml",
}


@pytest.mark.parametrize("model", ["k1_only", "plumb_bob", "rational", "fisheye"])
@pytest.mark.parametrize("fmt", list(_EXT))
def test_camera_format_round_trips_or_refuses(tmp_path, fmt, model):
    """Every camera format either reproduces the model exactly (so any pair of formats that
    can hold it converts without loss) or refuses with a reason and writes nothing."""
    from calibkit.camera import CameraModel, load_camera, save_camera

    dist = {
        "k1_only": [-0.09, 0, 0, 0, 0],
        "plumb_bob": [-0.11, 0.07, 3e-4, -2e-4, -0.01],
        "rational": [-0.3, 0.1, 1e-4, 2e-4, 0.01, -0.05, 0.02, 0.003],
        "fisheye": [0.02, -0.01, 0.003, -0.0005],
    }[model]
    cam = CameraModel(
        K=np.array([[612.25, 0, 321.5], [0, 611.75, 238.25], [0, 0, 1]]),
        dist=np.array(dist), model="fisheye" if model == "fisheye" else ("rational" if model == "rational" else "plumb_bob"),
        width=640, height=480, name="cam0",
    )  # fmt: skip
    out = tmp_path / f"c{_EXT[fmt]}"
    try:
        save_camera(out, cam, fmt=fmt)
    except InputError as exc:
        assert not out.exists() and len(str(exc)) > 20
        assert (fmt, model) in {
            ("visp", "plumb_bob"), ("visp", "rational"), ("visp", "fisheye"),
            ("kalibr", "rational"), ("kalibr", "plumb_bob"), ("mrcal", "fisheye"), ("realsense", "rational"), ("realsense", "fisheye"),
        }, (fmt, model, str(exc))  # fmt: skip
        return
    back = load_camera(out, fmt=fmt)
    assert back.model == cam.model and (back.width, back.height) == (640, 480)
    np.testing.assert_allclose(back.K, cam.K, atol=1e-9)
    np.testing.assert_allclose(back.dist, cam.dist, atol=1e-12)


@pytest.mark.parametrize("fmt", list(_EXT))
def test_truncated_camera_files_are_clear_errors(tmp_path, fmt):
    from calibkit.camera import CameraModel, save_camera

    cam = CameraModel(K=np.array([[600.0, 0, 320], [0, 600, 240], [0, 0, 1]]), dist=np.array([-0.05, 0, 0, 0, 0]),
                      model="plumb_bob", width=640, height=480, name="cam0")  # fmt: skip
    good = tmp_path / f"c{_EXT[fmt]}"
    save_camera(good, cam, fmt=fmt)
    text = good.read_text()
    cut = tmp_path / f"cut{_EXT[fmt]}"
    cut.write_text(text[: len(text) // 2])
    code, _, err = run_cli("convert", str(cut), str(tmp_path / "o.yaml"), "--from", fmt)
    assert_one_line_error(code, err, str(cut))
