"""Files people have (issue 19): what printed precision, headers, units, enum strings and
other tools' conventions do to calibkit's readers and writers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import assert_one_line_error, run_cli
from scipy.spatial.transform import Rotation

from calibkit.camera import CameraModel, load_camera, save_camera
from calibkit.pose_io import read_pose_file


def _poses(n: int = 4, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    T[:, :3, 3] = rng.uniform(-0.8, 0.8, (n, 3))
    return T


def test_matrix4x4_six_decimals_count_header_ids_and_unit(tmp_path: Path) -> None:
    T = _poses()
    p = tmp_path / "m.txt"
    with open(p, "w") as fh:
        fh.write(f"{len(T)}\n")
        for i, M in enumerate(T):
            Mm = M.copy()
            Mm[:3, 3] *= 1000  # millimetres
            fh.write(f"img{i:03d} " + " ".join(f"{v:.6f}" for v in Mm.ravel()) + "\n")
    tab = read_pose_file(p, "matrix4x4", unit="mm")
    assert tab.ids == tuple(f"img{i:03d}" for i in range(len(T)))
    assert np.allclose(tab.T[:, :3, 3], T[:, :3, 3], atol=1e-8)
    assert np.allclose(tab.T[:, :3, :3], T[:, :3, :3], atol=2e-6)
    R = tab.T[:, :3, :3]
    assert np.allclose(np.einsum("nji,njk->nik", R, R), np.eye(3), atol=1e-12)
    code, _, err = run_cli(
        "convert", str(p), str(tmp_path / "m.csv"), "--from", "matrix4x4", "--unit", "mm"
    )
    assert code == 0, err
    body = (tmp_path / "m.csv").read_text().splitlines()
    assert body[0].startswith("id,x_m") and body[1].startswith("img000,")
    assert abs(float(body[1].split(",")[1]) - T[0, 0, 3]) < 1e-8


def test_rotation_precision_repaired_with_a_warning_and_typos_refused(tmp_path: Path) -> None:
    T = _poses(2)
    p = tmp_path / "m4.txt"
    with open(p, "w") as fh:
        for M in T:
            for row in M:
                fh.write(" ".join(f"{v:.4f}" for v in row) + "\n")
    code, _, err = run_cli("convert", str(p), str(tmp_path / "o.csv"), "--from", "matrix4x4")
    assert code == 0 and "re-orthonormalised" in err, err
    bad = p.read_text().splitlines()
    bad[0] = "0.5 0.5 0.5 0"
    p.write_text("\n".join(bad) + "\n")
    code, _, err = run_cli("convert", str(p), str(tmp_path / "o2.csv"), "--from", "matrix4x4")
    assert_one_line_error(code, err, "not orthonormal", "re-orthonormalised as printed precision")
    # a count line that disagrees with the file
    p2 = tmp_path / "c.txt"
    p2.write_text("3\n" + " ".join(f"{v:.9f}" for v in T[0].ravel()) + "\n")
    code, _, err = run_cli("convert", str(p2), str(tmp_path / "o3.csv"), "--from", "matrix4x4")
    assert_one_line_error(code, err, "count line says 3")


@pytest.mark.parametrize("fmt", ["tum", "kitti"])
def test_text_pose_formats_take_the_unit(tmp_path: Path, fmt: str) -> None:
    T = _poses(3)
    p = tmp_path / f"p.{fmt}.txt"
    q = Rotation.from_matrix(T[:, :3, :3]).as_quat()
    with open(p, "w") as fh:
        for i, M in enumerate(T):
            t = 1000 * M[:3, 3]
            if fmt == "tum":
                fh.write(f"{i + 0.5} " + " ".join(f"{v:.12g}" for v in (*t, *q[i])) + "\n")
            else:
                A = M[:3].copy()
                A[:, 3] = t
                fh.write(" ".join(f"{v:.12e}" for v in A.ravel()) + "\n")
    tab = read_pose_file(p, fmt, unit="mm")
    assert np.allclose(tab.T[:, :3, 3], T[:, :3, 3], atol=1e-9)


def test_realsense_enum_string_and_fisheye_labelled_plumb_bob(tmp_path: Path) -> None:
    p = tmp_path / "rs.json"
    p.write_text('{"width": 640, "height": 480, "fx": 600, "fy": 601, "ppx": 320, "ppy": 240, '
                 '"model": "distortion.brown_conrady", "coeffs": [0.1, -0.2, 0.001, 0.002, 0.03]}')  # fmt: skip
    cam = load_camera(p)
    assert cam.model == "plumb_bob" and np.allclose(cam.dist, [0.1, -0.2, 0.001, 0.002, 0.03])
    # the ROS fisheye calibrator's file: 4 Kannala-Brandt coefficients under plumb_bob
    doc = {
        "image_width": 800, "image_height": 503, "camera_name": "fe",
        "camera_matrix": {"rows": 3, "cols": 3, "data": [290.05, 0, 399.94, 0, 289.39, 273.89, 0, 0, 1]},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 4, "data": [-0.030464, -0.019695, 0.002098, 0.00103]},
    }  # fmt: skip
    f = tmp_path / "ost.yaml"
    f.write_text(yaml.safe_dump(doc))
    _, _, err = run_cli("inspect", str(f))
    assert "looks like the ROS fisheye calibrator" in err and "equidistant" in err, err
    # a genuine 4-coefficient plumb_bob (k3 = 0 left out) of a normal lens: no such warning
    doc["camera_matrix"]["data"] = [600.0, 0, 400, 0, 600, 250, 0, 0, 1]
    doc["distortion_coefficients"]["data"] = [-0.1, 0.05, 0.001, 0.0]
    f.write_text(yaml.safe_dump(doc))
    _, _, err = run_cli("inspect", str(f))
    assert "fisheye calibrator" not in err


def test_kalibr_camchain_key_and_rostopic(tmp_path: Path) -> None:
    cam = CameraModel(K=np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]),
                      dist=np.array([-0.1, 0.02, 0.0, 0.0, 0.0]), model="plumb_bob",
                      width=640, height=480, name="camera")  # fmt: skip
    src = tmp_path / "cam.yaml"
    save_camera(src, cam)
    code, _, err = run_cli("convert", str(src), str(tmp_path / "chain.yaml"), "--to", "kalibr")
    assert code == 0, err
    d = yaml.safe_load((tmp_path / "chain.yaml").read_text())
    assert list(d) == ["cam0"] and d["cam0"]["rostopic"] == "/cam0/image_raw"
    assert {
        "camera_model",
        "intrinsics",
        "distortion_model",
        "distortion_coeffs",
        "resolution",
    } <= set(d["cam0"])
    code, _, err = run_cli("convert", str(src), str(tmp_path / "chain2.yaml"), "--to", "kalibr",
                           "--rostopic", "/left/image_raw")  # fmt: skip
    assert (
        code == 0
        and yaml.safe_load((tmp_path / "chain2.yaml").read_text())["cam0"]["rostopic"]
        == "/left/image_raw"
    )
    code, _, err = run_cli("convert", str(src), str(tmp_path / "ros.yaml"), "--rostopic", "/x")
    assert_one_line_error(code, err, "rostopic", "Kalibr")
    assert not (tmp_path / "ros.yaml").exists()


def test_moveit_gui_samples_yaml(tmp_path: Path) -> None:
    """The samples MoveIt Calibration's GUI saves: YAML list of effector_wrt_world (T_base_ee)
    and object_wrt_sensor (T_cam_target), 16 numbers row-major each."""
    A, B = _poses(5, 1), _poses(5, 2)
    p = tmp_path / "samples.yaml"
    with open(p, "w") as fh:
        for a, b in zip(A, B, strict=True):
            fh.write("- effector_wrt_world: [" + ", ".join(f"{v:.12g}" for v in a.ravel()) + "]\n")
            fh.write("  object_wrt_sensor: [" + ", ".join(f"{v:.12g}" for v in b.ravel()) + "]\n")
    rob = read_pose_file(p, "moveit-samples", part="robot")
    tgt = read_pose_file(p, "moveit-samples", part="target")
    np.testing.assert_allclose(rob.T, A, atol=1e-10)
    np.testing.assert_allclose(tgt.T, B, atol=1e-10)
    code, _, err = run_cli("convert", str(p), str(tmp_path / "r.csv"), "--part", "robot")
    assert code == 0, err  # detected by content
    bad = tmp_path / "bad.yaml"
    bad.write_text("- effector_wrt_world: [1, 2, 3]\n  object_wrt_sensor: [1]\n")
    code, _, err = run_cli("convert", str(bad), str(tmp_path / "b.csv"), "--part", "robot")
    assert_one_line_error(code, err, "16 numbers")


@pytest.mark.parametrize("ext", ["yml", "xml"])
def test_opencv_stereo_file(tmp_path: Path, ext: str) -> None:
    """stereoCalibrate's K1 D1 K2 D2 R T as scripts save them with cv2.FileStorage:
    one camera by --camera-name left|right, the extrinsic as T_right_left."""
    import cv2

    p = tmp_path / f"stereo.{ext}"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    fs.write("K1", np.array([[700.0, 0, 640], [0, 701, 360], [0, 0, 1]]))
    fs.write("D1", np.array([[-0.1, 0.02, 0.001, -0.001, 0.003]]))
    fs.write("K2", np.array([[705.0, 0, 630], [0, 704, 355], [0, 0, 1]]))
    fs.write("D2", np.array([[-0.12, 0.03, 0.0, 0.0, 0.001, 0.0, 0.0, 0.0]]))
    fs.write("R", np.eye(3))
    fs.write("T", np.array([[-0.12], [0.0], [0.001]]))
    fs.release()
    from calibkit.camera import load_camera_document

    left, _ = load_camera_document(p, camera_name="left")
    right, extra = load_camera_document(p, camera_name="right")
    assert left.fx == 700 and left.model == "plumb_bob" and left.size == (1280, 720)
    assert np.allclose(left.dist, [-0.1, 0.02, 0.001, -0.001, 0.003])
    assert right.fx == 705 and right.model == "rational"
    np.testing.assert_allclose(extra["T_right_left"][:3, 3], [-0.12, 0.0, 0.001])
    code, _, err = run_cli("convert", str(p), str(tmp_path / "x.yaml"))
    assert_one_line_error(code, err, "--camera-name left or right")
    code, _, err = run_cli("convert", str(p), str(tmp_path / "r.yaml"), "--camera-name", "right")
    assert code == 0 and load_camera(tmp_path / "r.yaml").fx == 705


@pytest.mark.parametrize("ext", ["yml", "xml"])
def test_opencv_stereo_written_and_read_by_opencv(tmp_path: Path, ext: str) -> None:
    """--to opencv-stereo: a Kalibr camchain's cam0/cam1 (cam1 T_cn_cnm1) become K1 D1 K2
    D2 R T, which OpenCV's FileStorage reads and stereoRectify accepts, and which calibkit
    reads back to the same cameras and T_right_left."""
    import cv2

    from calibkit.camera import load_stereo_pair
    from calibkit.geometry import make_transform, matrix_from_rotvec

    T = make_transform(matrix_from_rotvec([0.01, -0.02, 0.005]), [-0.11, 0.002, 0.001])
    chain = {
        "cam0": {"camera_model": "pinhole", "intrinsics": [700.0, 701.0, 640.0, 360.0],
                 "distortion_model": "radtan", "distortion_coeffs": [-0.1, 0.02, 1e-3, -1e-3],
                 "resolution": [1280, 720], "rostopic": "/cam0/image_raw"},
        "cam1": {"camera_model": "pinhole", "intrinsics": [705.0, 704.0, 630.0, 355.0],
                 "distortion_model": "radtan", "distortion_coeffs": [-0.12, 0.03, 0.0, 2e-4],
                 "resolution": [1280, 720], "rostopic": "/cam1/image_raw",
                 "T_cn_cnm1": T.tolist()},
    }  # fmt: skip
    src = tmp_path / "camchain.yaml"
    src.write_text(yaml.safe_dump(chain))
    dst = tmp_path / f"stereo.{ext}"
    code, _, err = run_cli("convert", str(src), str(dst), "--to", "opencv-stereo")
    assert code == 0, err
    fs = cv2.FileStorage(str(dst), cv2.FILE_STORAGE_READ)
    K1, D1, K2, D2 = (fs.getNode(k).mat() for k in ("K1", "D1", "K2", "D2"))
    R, Tv = fs.getNode("R").mat(), fs.getNode("T").mat()
    size = (int(fs.getNode("image_width").real()), int(fs.getNode("image_height").real()))
    fs.release()
    assert size == (1280, 720) and K1[0, 0] == 700 and K2[1, 1] == 704
    np.testing.assert_allclose(D2.ravel(), [-0.12, 0.03, 0.0, 2e-4, 0.0])
    np.testing.assert_allclose(R, T[:3, :3], atol=1e-15)
    np.testing.assert_allclose(Tv.ravel(), T[:3, 3], atol=1e-15)
    P2 = cv2.stereoRectify(K1, D1, K2, D2, size, R, Tv)[3]
    assert abs(P2[0, 3] / P2[0, 0] - (-np.linalg.norm(Tv))) < 1e-9  # baseline in P2
    left, right, T_back = load_stereo_pair(dst)
    assert (left.fx, right.fx) == (700, 705) and left.model == right.model == "plumb_bob"
    np.testing.assert_allclose(T_back, T, atol=1e-15)
    # the stereo file converts to itself
    code, _, err = run_cli(
        "convert", str(dst), str(tmp_path / f"again.{ext}"), "--to", "opencv-stereo"
    )
    assert code == 0, err
    np.testing.assert_allclose(load_stereo_pair(tmp_path / f"again.{ext}")[2], T, atol=1e-15)
    # refused: a fisheye pair, a camchain without the extrinsic, a single camera
    chain["cam0"]["distortion_model"] = "equidistant"
    src.write_text(yaml.safe_dump(chain))
    code, _, err = run_cli("convert", str(src), str(tmp_path / "f.yml"), "--to", "opencv-stereo")
    assert_one_line_error(code, err, "fisheye")
    chain["cam0"]["distortion_model"] = "radtan"
    del chain["cam1"]["T_cn_cnm1"]
    src.write_text(yaml.safe_dump(chain))
    code, _, err = run_cli("convert", str(src), str(tmp_path / "g.yml"), "--to", "opencv-stereo")
    assert_one_line_error(code, err, "T_cn_cnm1")
    mono = tmp_path / "mono.yaml"
    save_camera(mono, left)
    code, _, err = run_cli("convert", str(mono), str(tmp_path / "h.yml"), "--to", "opencv-stereo")
    assert_one_line_error(code, err, "not a stereo file")
    assert not any((tmp_path / n).exists() for n in ("f.yml", "g.yml", "h.yml"))


def test_visp_models(tmp_path: Path) -> None:
    """ViSP: a distorted camera gets no perspectiveProjWithoutDistortion model; kdu is fitted
    on pixels (its inverse within a pixel over a 640x480 image with kud = -0.2); a fisheye
    is ViSP's Kannala-Brandt model and reads back exactly."""
    import xml.etree.ElementTree as ET

    from calibkit.camera._files import _visp_kdu, camera_to_visp_xml

    K = np.array([[600.0, 0, 320], [0, 600, 240], [0, 0, 1]])
    cam = CameraModel(
        K=K, dist=np.array([-0.2, 0, 0, 0, 0.0]), model="plumb_bob", width=640, height=480
    )
    root = ET.fromstring(camera_to_visp_xml(cam))
    types = [m.findtext("type") for m in root.iter("model")]
    assert types == ["perspectiveProjWithDistortion"]
    kdu, err = _visp_kdu(cam)
    # the best single kdu, by brute force over a fine grid, is no better
    uu, vv = np.meshgrid(np.linspace(0, 639, 64), np.linspace(0, 479, 48))
    xd, yd = (uu.ravel() - 320) / 600, (vv.ravel() - 240) / 600
    und = cam.undistort_normalized(np.column_stack([xd, yd]))
    r2 = xd**2 + yd**2
    grid = np.linspace(kdu - 0.05, kdu + 0.05, 201)
    best = min(
        float(
            np.max(
                np.hypot(
                    600 * (und[:, 0] - xd * (1 + g * r2)), 600 * (und[:, 1] - yd * (1 + g * r2))
                )
            )
        )
        for g in grid
    )
    assert err <= 1.5 * best + 0.05 and err < 5.0, (err, best)
    p = tmp_path / "v.xml"
    p.write_text(camera_to_visp_xml(cam))
    assert np.allclose(load_camera(p).dist, cam.dist)
    fe = CameraModel(
        K=K, dist=np.array([-0.03, -0.02, 0.005, 0.0006]), model="fisheye", width=640, height=480
    )
    with pytest.warns(Warning, match="ViSP >= 3.6"):  # ViSP 3.5 (Debian 12) cannot read it
        p.write_text(camera_to_visp_xml(fe))
    assert "needs ViSP >= 3.6" in p.read_text()
    assert [m.findtext("type") for m in ET.parse(p).getroot().iter("model")] == [
        "ProjWithKannalaBrandtDistortion"
    ]
    back = load_camera(p)
    assert back.model == "fisheye" and np.allclose(back.dist, fe.dist) and np.allclose(back.K, K)


def test_ids_file_names_poses_without_ids(tmp_path: Path) -> None:
    T = _poses(3)
    p = tmp_path / "k.txt"
    p.write_text("".join(" ".join(f"{v:.12e}" for v in M[:3].ravel()) + "\n" for M in T))
    ids = tmp_path / "ids.txt"
    ids.write_text("img_a\n# a comment\nimg_b\n\nimg_c\n")
    code, _, err = run_cli(
        "convert", str(p), str(tmp_path / "o.csv"), "--from", "kitti", "--ids", str(ids)
    )
    assert code == 0, err
    assert [ln.split(",")[0] for ln in (tmp_path / "o.csv").read_text().splitlines()[1:]] == [
        "img_a",
        "img_b",
        "img_c",
    ]
    ids.write_text("a\nb\n")
    code, _, err = run_cli(
        "convert", str(p), str(tmp_path / "o2.csv"), "--from", "kitti", "--ids", str(ids)
    )
    assert_one_line_error(code, err, "2 ids for 3 poses")


def _opencv_stereo(p: Path, R: object, T: object) -> Path:
    import cv2

    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    for i in (1, 2):
        fs.write(f"K{i}", np.array([[700.0, 0, 640], [0, 701, 360], [0, 0, 1]]))
        fs.write(f"D{i}", np.array([[-0.1, 0.02, 0.001, -0.001, 0.003]]))
    for key, v in (("R", R), ("T", T)):
        fs.write(key, v if isinstance(v, str) else np.asarray(v, float))
    fs.release()
    return p


def test_stereo_rotation_vector_read_by_rodrigues(tmp_path: Path) -> None:
    """R saved as stereoCalibrate's 3x1 om: read through Rodrigues (issue 32 item 5)."""
    import cv2

    from calibkit.camera import load_stereo_pair

    om = np.array([[0.01], [-0.02], [0.03]])
    p = _opencv_stereo(tmp_path / "s.yml", om, [[-0.06], [0.001], [0.0]])
    _, _, T = load_stereo_pair(p)
    np.testing.assert_allclose(T[:3, :3], cv2.Rodrigues(om)[0], atol=1e-14)
    np.testing.assert_allclose(T[:3, 3], [-0.06, 0.001, 0.0])


@pytest.mark.parametrize(
    ("R", "T", "words"),
    [
        (np.eye(3), [[-0.06], [0.001]], "T has 2 number"),
        (np.eye(3), "left of the right one", "T: 'left of"),
        (np.ones((2, 2)), [[-0.06], [0], [0]], "R has 4 number"),
        (np.eye(3), [[-60.0], [0.0], [0.0]], "looks like millimetres"),
        (np.eye(3), [[0.0], [0.0], [0.0]], "at one place"),
    ],
)
def test_bad_stereo_files_one_line(tmp_path: Path, R: object, T: object, words: str) -> None:
    p = _opencv_stereo(tmp_path / "s.yml", R, T)
    code, _, err = run_cli("convert", str(p), str(tmp_path / "o.yml"), "--to", "opencv-stereo")
    assert_one_line_error(code, err, words)
    assert not (tmp_path / "o.yml").exists()


@pytest.mark.parametrize(
    ("T", "words"),
    [
        (np.eye(4)[:3].tolist(), "shape (3, 4)"),
        (0.06, "scalar"),
        ("identity", "not a matrix of numbers"),
        ([[1, 0, 0, 0.05], [0, 1, 0], [0, 0, 1, 0], [0, 0, 0, 1]], "not a matrix of numbers"),
        ([[1, 0, 0, -50.0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], "millimetres"),
    ],
)
def test_bad_camchain_extrinsic_one_line(tmp_path: Path, T: object, words: str) -> None:
    cam = {
        "camera_model": "pinhole",
        "intrinsics": [700.0, 701.0, 640.0, 360.0],
        "distortion_model": "radtan",
        "distortion_coeffs": [-0.1, 0.02, 1e-3, -1e-3],
        "resolution": [1280, 720],
        "rostopic": "/cam0/image_raw",
    }
    src = tmp_path / "camchain.yaml"
    src.write_text(yaml.safe_dump({"cam0": cam, "cam1": {**cam, "T_cn_cnm1": T}}))
    code, _, err = run_cli("convert", str(src), str(tmp_path / "o.yml"), "--to", "opencv-stereo")
    assert_one_line_error(code, err, words)
