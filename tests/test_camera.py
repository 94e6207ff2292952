"""CameraModel: projection vs OpenCV, unproject round trips, undistortion, file round trips."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from calibkit.camera import (
    CameraModel,
    camera_checks,
    field_of_view_deg,
    load_camera,
    load_camera_document,
    save_camera,
)
from calibkit.errors import InputError

K = np.array([[610.0, 0.0, 318.2], [0.0, 612.5, 241.7], [0.0, 0.0, 1.0]])
MODELS = {
    "pinhole": CameraModel(K=K, dist=np.zeros(5), model="plumb_bob", width=640, height=480),
    "plumb_bob": CameraModel(
        K=K, dist=[-0.28, 0.09, 1.2e-3, -4e-4, -0.01], model="plumb_bob", width=640, height=480
    ),
    "rational": CameraModel(
        K=K,
        dist=[0.4, -0.2, 8e-4, 3e-4, 0.05, 0.7, -0.1, 0.09],
        model="rational",
        width=640,
        height=480,
    ),
    "fisheye": CameraModel(
        K=np.array([[300.0, 0, 320], [0, 300.0, 240], [0, 0, 1]]),
        dist=[0.05, -0.01, 0.003, -0.0005],
        model="fisheye",
        width=640,
        height=480,
    ),
}


def _points_in_view(cam: CameraModel, rng: np.random.Generator, n: int = 500) -> np.ndarray:
    """Random 3D points whose projections fall inside the image."""
    uv = np.column_stack([rng.uniform(0, cam.width - 1, n), rng.uniform(0, cam.height - 1, n)])
    z = rng.uniform(0.2, 3.0, n)
    return cam.unproject(uv, z)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_project_matches_opencv(name, rng):
    cam = MODELS[name]
    p = _points_in_view(cam, rng)
    assert np.all(np.isfinite(p))
    uv = cam.project(p)
    if cam.model == "fisheye":
        ref, _ = cv2.fisheye.projectPoints(
            p.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cam.K, cam.dist
        )
    else:
        ref, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), cam.K, cam.dist)
    assert np.abs(uv - ref.reshape(-1, 2)).max() < 1e-8


@pytest.mark.parametrize("name", sorted(MODELS))
def test_unproject_round_trip(name, rng):
    cam = MODELS[name]
    p = _points_in_view(cam, rng, 2000)
    back = cam.unproject(cam.project(p), p[:, 2])
    err = np.linalg.norm(back - p, axis=1).max()
    assert err <= (1e-9 if name == "pinhole" else 1e-6)


@pytest.mark.parametrize("name", ["plumb_bob", "rational"])
def test_undistort_points_matches_opencv(name, rng):
    cam = MODELS[name]
    uv = np.column_stack([rng.uniform(0, 639, 300), rng.uniform(0, 479, 300)])
    ours = cam.undistort_points(uv)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)
    ref = cv2.undistortPoints(uv.reshape(-1, 1, 2), cam.K, cam.dist, None, cam.K, criteria=crit)
    assert np.abs(ours - ref.reshape(-1, 2)).max() < 1e-6


def test_unproject_depth_handling():
    cam = MODELS["pinhole"]
    p = cam.unproject([[318.2, 241.7], [100.0, 50.0], [10.0, 10.0]], [1.5, 0.0, np.nan])
    assert np.allclose(p[0], [0.0, 0.0, 1.5])
    assert np.all(np.isnan(p[1])) and np.all(np.isnan(p[2]))
    assert np.all(np.isnan(cam.project([[0.0, 0.0, -1.0]])))


def test_rays_are_unit_and_point_at_projection(rng):
    cam = MODELS["plumb_bob"]
    p = _points_in_view(cam, rng, 50)
    r = cam.rays(cam.project(p))
    assert np.allclose(np.linalg.norm(r, axis=1), 1.0)
    assert np.allclose(r, p / np.linalg.norm(p, axis=1, keepdims=True), atol=1e-9)


def test_folded_distortion_gives_nan_not_wrong_point():
    # k1 strongly negative with no higher terms folds over at r = 1/sqrt(3|k1|).
    cam = CameraModel(K=K, dist=[-0.6, 0, 0, 0, 0], model="plumb_bob", width=640, height=480)
    r_fold = 1 / np.sqrt(3 * 0.6)
    assert cam.valid_radius_normalized == pytest.approx(r_fold, rel=1e-3)
    xy = cam.undistort_normalized([[0.9 * r_fold * (1 - 0.6 * (0.9 * r_fold) ** 2), 0.0]])
    assert np.isfinite(xy).all()
    out = cam.undistort_normalized([[0.9, 0.0]])  # beyond the maximum distorted radius
    assert np.isnan(out).all()
    assert any(
        "folds over" in w
        for w in camera_checks(cam.with_(K=np.array([[200.0, 0, 320], [0, 200, 240], [0, 0, 1]])))
    )


def test_undistort_image_straightens_lines():
    cam = MODELS["plumb_bob"]
    # Draw the distorted image of a straight horizontal line, undistort, check it is straight.
    xs = np.linspace(-0.45, 0.45, 400)
    p = np.column_stack([xs, np.full_like(xs, 0.25), np.ones_like(xs)])
    uv = cam.project(p)
    img = np.zeros((480, 640), np.uint8)
    for u, v in uv:
        cv2.circle(img, (round(u), round(v)), 1, 255, -1)
    und = cam.undistort_image(img)
    ys, xs_px = np.nonzero(und > 100)
    keep = (xs_px > 60) & (xs_px < 580)
    expected_v = K[1, 1] * 0.25 + K[1, 2]
    assert np.abs(ys[keep] - expected_v).max() < 2.5


def test_invalid_models():
    with pytest.raises(InputError, match="unknown distortion model"):
        CameraModel(K=K, dist=[0] * 5, model="tangential", width=640, height=480)
    with pytest.raises(InputError, match="takes 4 coefficients, got 5"):
        CameraModel(K=K, dist=[0] * 5, model="fisheye", width=640, height=480)
    with pytest.raises(InputError, match="focal lengths must be positive"):
        CameraModel(K=np.diag([-1.0, 1.0, 1.0]), dist=[], model="plumb_bob", width=640, height=480)
    with pytest.raises(InputError, match="NaN"):
        CameraModel(K=K, dist=[np.nan, 0, 0, 0, 0], model="plumb_bob", width=640, height=480)


@pytest.mark.parametrize("name", sorted(MODELS))
@pytest.mark.parametrize(
    "ext,fmt", [(".yaml", None), (".json", None), (".xml", None), (".yml", "opencv")]
)
def test_file_round_trips(tmp_path, name, ext, fmt):
    cam = MODELS[name].with_(name="cam_" + name)
    path = tmp_path / f"c{ext}"
    save_camera(path, cam, fmt=fmt, extra={"rms_px": 0.123})
    back, doc = load_camera_document(path)
    assert back.allclose(cam, rtol=1e-15, atol=1e-15)
    assert back.name == cam.name
    assert float(doc["rms_px"]) == pytest.approx(0.123)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "temp file left behind"


@pytest.mark.parametrize("name", ["pinhole", "plumb_bob", "fisheye"])
def test_realsense_round_trip(tmp_path, name):
    cam = MODELS[name]
    d = cam.to_realsense()
    assert set(d) == {"width", "height", "fx", "fy", "ppx", "ppy", "model", "coeffs"}
    assert CameraModel.from_realsense(d).allclose(cam)
    save_camera(tmp_path / "rs.json", cam, fmt="realsense")
    assert load_camera(tmp_path / "rs.json").allclose(cam)


def test_realsense_refuses_rational():
    with pytest.raises(InputError, match="no 8-coefficient"):
        MODELS["rational"].to_realsense()


def test_reads_hand_written_ros_camera_info(tmp_path):
    # As written by ROS camera_calibration / camera_info_manager.
    text = """image_width: 1280
image_height: 720
camera_name: narrow_stereo/left
camera_matrix:
  rows: 3
  cols: 3
  data: [911.4, 0, 641.2, 0, 910.9, 362.3, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.1023, -0.2651, 0.0011, -0.0004, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [911.4, 0, 641.2, 0, 0, 910.9, 362.3, 0, 0, 0, 1, 0]
"""
    p = tmp_path / "left.yaml"
    p.write_text(text)
    cam = load_camera(p)
    assert cam.size == (1280, 720)
    assert cam.name == "narrow_stereo/left"
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (911.4, 910.9, 641.2, 362.3)
    assert cam.dist[1] == pytest.approx(-0.2651)


def test_reads_opencv_sample_file(shared_datasets):
    cam = load_camera(shared_datasets / "opencv_chessboard_left_right" / "left_intrinsics.yml")
    assert cam.fx == pytest.approx(535.91573396163199)
    assert cam.cy == pytest.approx(235.57082909788173)
    assert cam.dist[4] == pytest.approx(0.23839153080878486)
    assert cam.size == (640, 480)


def test_field_of_view():
    cam = CameraModel(
        K=np.array([[320.0, 0, 319.5], [0, 320.0, 239.5], [0, 0, 1]]),
        dist=[],
        model="plumb_bob",
        width=640,
        height=480,
    )
    h, v = field_of_view_deg(cam)
    assert h == pytest.approx(2 * np.degrees(np.arctan(319.5 / 320)), abs=1e-9)
    assert v == pytest.approx(2 * np.degrees(np.arctan(239.5 / 320)), abs=1e-9)


@pytest.mark.parametrize(
    "text,match",
    [
        ("image_width: 640\nimage_height: [480\n", "malformed YAML: line"),
        ("image_width: 640\nimage_height: 480\n", "missing camera matrix"),
        (
            "image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1]}\n",
            "says 3x3 but has 5 values",
        ),
        (
            "image_width: 640\ncamera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 240, 0, 0, 1]}\n",
            "missing image size",
        ),
        ("kind: handeye\n", "not a camera file"),
        (
            "image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [.nan, 0, 320, 0, 500, 240, 0, 0, 1]}\n",
            "NaN",
        ),
    ],
)
def test_bad_camera_files(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(InputError, match=match) as info:
        load_camera(p)
    assert str(p) in str(info.value)


def test_bad_json(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text('{"fx": 1,')
    with pytest.raises(InputError, match="malformed JSON: line 1"):
        load_camera(p)
    p.write_text(json.dumps({"fx": 500, "fy": 500, "ppx": 320, "ppy": 240, "width": 640}))
    with pytest.raises(InputError, match="missing RealSense field"):
        load_camera(p)
