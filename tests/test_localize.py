"""Localisation estimators on synthetic RGB-D frames with known object centres."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from calibkit.errors import InputError
from calibkit.geometry import make_transform, matrix_from_rotvec, transform_points
from calibkit.localize import ESTIMATORS, depth_from_uint16, estimate, to_base
from calibkit.synthetic import SCENE_CAMERA, render_scene_frame

CAM = SCENE_CAMERA


@pytest.fixture(scope="module")
def frames():
    rng = np.random.default_rng(0)
    return [render_scene_frame(CAM, rng, occlusion="none") for _ in range(6)]


def _errors(frames, method, truth_key, **kw):
    e = []
    for fr in frames:
        for b, c in zip(fr["boxes"], fr[truth_key], strict=True):
            if np.all(np.isfinite(b)):
                est = estimate(method, CAM, fr["depth_m"], b, **kw)
                assert est.status == "ok", est.reason
                e.append(np.linalg.norm(est.p_cam - c))
    return np.array(e)


def test_surface_estimators_find_the_visible_surface(frames):
    # Unoccluded spheres: median depth and the weighted centroid estimate the near surface
    # to within the depth noise and the sphere's curvature (a few mm), not the centre.
    for m in ("median", "weighted_centroid"):
        e_surf = _errors(frames, m, "surface_cam")
        e_cent = _errors(frames, m, "centres_cam")
        assert np.sqrt(np.mean(e_surf**2)) < 0.015
        assert np.sqrt(np.mean(e_cent**2)) > 0.02  # about one radius off the centre


def test_sphere_estimator_recovers_centres_unoccluded(frames):
    e = _errors(frames, "sphere", "centres_cam", radius_m=0.0375)
    assert np.sqrt(np.mean(e**2)) < 0.005
    e_wc = _errors(frames, "weighted_centroid", "centres_cam")
    assert np.sqrt(np.mean(e**2)) < 0.3 * np.sqrt(np.mean(e_wc**2))


def test_truth_labels():
    fr = render_scene_frame(CAM, np.random.default_rng(1), occlusion="none")
    b = fr["boxes"][0]
    assert estimate("median", CAM, fr["depth_m"], b).truth == "surface"
    assert estimate("sphere", CAM, fr["depth_m"], b).truth == "centre"


def test_all_zero_depth_box_is_rejected_with_reason():
    depth = np.full((480, 640), np.nan, np.float32)
    for m in ESTIMATORS:
        est = estimate(m, CAM, depth, [100, 100, 160, 160])
        assert est.status == "rejected" and est.reason and np.all(np.isnan(est.p_cam))


def test_sparse_depth_rejected_below_30_percent():
    depth = np.full((480, 640), np.nan, np.float32)
    depth[100:160, 100:115] = 0.8  # 25 % of the box
    est = estimate("median", CAM, depth, [100, 100, 160, 160])
    assert est.status == "rejected" and "25 %" in est.reason
    assert estimate("median", CAM, depth, [100, 100, 160, 160], min_valid_ratio=0.2).status == "ok"


def test_bad_inputs():
    depth = np.ones((240, 320), np.float32)
    with pytest.raises(InputError, match="depth image is 320x240, the camera is 640x480"):
        estimate("median", CAM, depth, [0, 0, 10, 10])
    depth = np.ones((480, 640), np.float32)
    with pytest.raises(InputError, match="outside the 640x480 image"):
        estimate("median", CAM, depth, [700, 10, 720, 30])
    with pytest.raises(InputError, match="unknown estimator"):
        estimate("mean", CAM, depth, [0, 0, 10, 10])
    with pytest.raises(InputError, match="uint16"):
        depth_from_uint16(depth, 0.001)


def test_depth_from_uint16_and_frames():
    raw = np.array([[0, 1000], [2500, 65535]], np.uint16)
    d = depth_from_uint16(raw, 0.001)
    assert np.isnan(d[0, 0]) and d[0, 1] == pytest.approx(1.0) and d[1, 0] == pytest.approx(2.5)
    T_ee_cam = make_transform(matrix_from_rotvec([0, 0, np.pi / 2]), [0.05, 0, 0.03])
    T_base_ee = make_transform(matrix_from_rotvec([np.pi, 0, 0]), [0.4, 0.1, 0.6])
    p = np.array([0.01, 0.02, 0.5])
    assert np.allclose(
        to_base(p, T_base_ee=T_base_ee, T_ee_cam=T_ee_cam),
        transform_points(T_base_ee @ T_ee_cam, p),
    )
    with pytest.raises(InputError, match="T_base_cam"):
        to_base(p)


@pytest.mark.parametrize("level", ["slight", "moderate", "severe"])
def test_occlusion_robust_estimator_beats_weighted_centroid(level):
    """RMSE against the object centres: calibkit's sphere estimator <= 0.3x weighted_centroid;
    median and weighted_centroid beat the centre pixel."""
    rng = np.random.default_rng({"slight": 11, "moderate": 12, "severe": 13}[level])
    frames = [render_scene_frame(CAM, rng, occlusion=level) for _ in range(10)]
    rmse = {}
    for m in ESTIMATORS:
        e = []
        for fr in frames:
            for b, c in zip(fr["boxes"], fr["centres_cam"], strict=True):
                if np.all(np.isfinite(b)):
                    est = estimate(m, CAM, fr["depth_m"], b, radius_m=0.0375)
                    if est.status == "ok":
                        e.append(np.linalg.norm(est.p_cam - c))
        assert len(e) >= 30
        rmse[m] = float(np.sqrt(np.mean(np.square(e))))
    assert rmse["sphere"] <= 0.3 * rmse["weighted_centroid"], rmse
    assert rmse["median"] < rmse["center"] and rmse["weighted_centroid"] < rmse["center"], rmse


def test_cli_synth_scene_and_localize(tmp_path):
    from conftest import run_cli

    from calibkit.io import read_csv_table

    code, _, err = run_cli(
        "--quiet",
        "synth",
        "scene",
        "--out",
        str(tmp_path / "s"),
        "--frames",
        "4",
        "--occlusion",
        "moderate",
    )
    assert code == 0, err
    code, _out, err = run_cli(
        "localize",
        "--camera",
        str(tmp_path / "s" / "camera.yaml"),
        "--depth",
        str(tmp_path / "s" / "depth"),
        "--boxes",
        str(tmp_path / "s" / "labels"),
        "-o",
        str(tmp_path / "p.csv"),
    )
    assert code == 0, err
    pts = read_csv_table(tmp_path / "p.csv")
    truth = read_csv_table(tmp_path / "s" / "truth.csv")
    assert pts.header[:11] == (
        "frame",
        "box",
        "class",
        "confidence",
        "box_w_px",
        "box_h_px",
        "box_u_px",
        "box_v_px",
        "x_cam_m",
        "y_cam_m",
        "z_cam_m",
    )
    got = {(r[0], r[1]): r for r in pts.rows}
    err_mm = []
    for r in truth.rows:
        g = got[(r[0], r[1])]
        if g[pts.header.index("status")] == "ok":
            xyz = [g[pts.header.index(c)] for c in ("x_cam_m", "y_cam_m", "z_cam_m")]
            err_mm.append(1000 * np.linalg.norm(np.array(xyz, float) - np.array(r[2:5], float)))
    assert len(err_mm) >= 12 and np.sqrt(np.mean(np.square(err_mm))) < 10
    # Eye-to-hand chain: base-frame columns.
    T = make_transform(matrix_from_rotvec([0.1, 0.2, -0.3]), [0.9, -0.1, 0.5])
    from calibkit.io import write_yaml

    write_yaml(
        tmp_path / "he.yaml",
        {"kind": "handeye", "setup": "eye-to-hand", "T_base_cam": {"matrix": T.tolist()}},
    )
    code, _, err = run_cli(
        "localize",
        "--camera",
        str(tmp_path / "s" / "camera.yaml"),
        "--depth",
        str(tmp_path / "s" / "depth"),
        "--boxes",
        str(tmp_path / "s" / "boxes.csv"),
        "--handeye",
        str(tmp_path / "he.yaml"),
        "-o",
        str(tmp_path / "pb.csv"),
    )
    assert code == 0, err
    pb = read_csv_table(tmp_path / "pb.csv")
    row = next(r for r in pb.rows if r[pb.header.index("status")] == "ok")
    col = pb.header.index
    p_cam = np.array([row[col(c)] for c in ("x_cam_m", "y_cam_m", "z_cam_m")], float)
    p_base = np.array([row[col(c)] for c in ("x_base_m", "y_base_m", "z_base_m")], float)
    assert np.allclose(p_base, T[:3, :3] @ p_cam + T[:3, 3], atol=1e-5)


def test_cli_localize_bad_inputs(tmp_path):
    import cv2
    from conftest import run_cli

    from calibkit.camera import save_camera

    save_camera(tmp_path / "cam.yaml", CAM)
    (tmp_path / "d").mkdir()
    cv2.imwrite(str(tmp_path / "d" / "f0.png"), np.zeros((240, 320), np.uint16))
    (tmp_path / "b.csv").write_text("frame,class,x0,y0,x1,y1\nf0,0,10,10,50,50\n")
    code, _, err = run_cli(
        "localize",
        "--camera",
        str(tmp_path / "cam.yaml"),
        "--depth",
        str(tmp_path / "d"),
        "--boxes",
        str(tmp_path / "b.csv"),
        "-o",
        str(tmp_path / "p.csv"),
    )
    assert code == 2 and "depth image is 320x240" in err and not (tmp_path / "p.csv").exists()
    cv2.imwrite(str(tmp_path / "d" / "f0.png"), np.zeros((480, 640), np.uint16))
    (tmp_path / "b.csv").write_text(
        "frame,class,x0,y0,x1,y1\nf0,0,10,10,50,50\nf0,0,700,10,720,50\n"
    )
    code, _out, err = run_cli(
        "localize",
        "--camera",
        str(tmp_path / "cam.yaml"),
        "--depth",
        str(tmp_path / "d"),
        "--boxes",
        str(tmp_path / "b.csv"),
        "--method",
        "median",
        "-o",
        str(tmp_path / "p.csv"),
    )
    assert code == 0, err
    text = (tmp_path / "p.csv").read_text()
    assert "rejected,only 0 % of the box has depth" in text and "outside the 640x480 image" in text
    assert ",0.000000," not in text  # never a 0 m point
    cv2.imwrite(str(tmp_path / "d" / "f0.png"), np.zeros((480, 640), np.uint8))
    code, _, err = run_cli(
        "localize",
        "--camera",
        str(tmp_path / "cam.yaml"),
        "--depth",
        str(tmp_path / "d"),
        "--boxes",
        str(tmp_path / "b.csv"),
        "-o",
        str(tmp_path / "p2.csv"),
    )
    assert code == 2 and "unknown depth unit" in err


def test_cli_localize_rerun(tmp_path):
    from conftest import run_cli

    run_cli("--quiet", "synth", "scene", "--out", str(tmp_path / "s"), "--frames", "2")
    args = [
        "localize",
        "--camera",
        str(tmp_path / "s" / "camera.yaml"),
        "--depth",
        str(tmp_path / "s" / "depth"),
        "--boxes",
        str(tmp_path / "s" / "labels"),
        "-o",
        str(tmp_path / "p.csv"),
    ]
    code, _, err = run_cli(*args, "--rerun", str(tmp_path / "p.rrd"))
    assert code == 0, err
    assert (tmp_path / "p.rrd").stat().st_size > 500
    code, _, err = run_cli(*args[:-1], str(tmp_path / "q.csv"), "--rerun", str(tmp_path / "p.txt"))
    assert code == 2 and "end in .rrd" in err and not (tmp_path / "q.csv").exists()


def test_cli_colour_detector_path(tmp_path):
    from conftest import run_cli

    from calibkit.io import read_csv_table

    run_cli(
        "--quiet",
        "synth",
        "scene",
        "--out",
        str(tmp_path / "s"),
        "--frames",
        "3",
        "--occlusion",
        "none",
    )
    code, _out, err = run_cli(
        "localize",
        "--camera",
        str(tmp_path / "s" / "camera.yaml"),
        "--depth",
        str(tmp_path / "s" / "depth"),
        "--rgb",
        str(tmp_path / "s" / "rgb"),
        "-o",
        str(tmp_path / "p.csv"),
    )
    assert code == 0, err
    pts = read_csv_table(tmp_path / "p.csv")
    truth = read_csv_table(tmp_path / "s" / "truth.csv")
    P = pts.floats(["x_cam_m", "y_cam_m", "z_cam_m"])
    C = truth.floats(["x_cam_m", "y_cam_m", "z_cam_m"])
    # Every true object is found by the colour detector and located within a few mm.
    nearest = np.min(np.linalg.norm(C[:, None] - P[None], axis=-1), axis=1)
    assert len(P) == len(C) and np.all(nearest < 0.01)
    code, _, err = run_cli(
        "localize",
        "--camera",
        str(tmp_path / "s" / "camera.yaml"),
        "--depth",
        str(tmp_path / "s" / "depth"),
        "-o",
        str(tmp_path / "q.csv"),
    )
    assert code == 2 and "exactly one of --boxes" in err


def test_cli_tool_offset_frame(tmp_path):
    """--tool-offset: the object in the TCP frame equals T_ee_tool⁻¹ · T_ee_cam · p_cam."""
    import csv

    import yaml
    from conftest import assert_one_line_error, run_cli

    d = tmp_path / "s"
    code, _, err = run_cli(
        "synth", "scene", "--out", str(d), "--frames", "2", "--eye-in-hand", "--seed", "2"
    )
    assert code == 0, err
    truth = yaml.safe_load((d / "handeye_truth.yaml").read_text())
    (d / "he.yaml").write_text(
        yaml.safe_dump({"kind": "handeye", "setup": "eye-in-hand", "T_ee_cam": truth["T_ee_cam"]})
    )
    base = ["localize", "--camera", str(d / "camera.yaml"), "--depth", str(d / "depth"), "--boxes", str(d / "labels"),
            "--handeye", str(d / "he.yaml"), "--robot-poses", str(d / "robot_poses.csv")]  # fmt: skip
    code, _, err = run_cli(*base, "--tool-offset", "10,0,150", "-o", str(tmp_path / "p.csv"))
    assert code == 0, err
    T_ee_cam = np.array(truth["T_ee_cam"]["matrix"])
    with open(tmp_path / "p.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["status"] == "ok"]
    assert rows
    for r in rows:
        p_cam = np.array([float(r[f"{a}_cam_m"]) for a in "xyz"])
        p_tool = np.array([float(r[f"{a}_tool_m"]) for a in "xyz"])
        np.testing.assert_allclose(
            p_tool, transform_points(T_ee_cam, p_cam) - [0.010, 0.0, 0.150], atol=2e-6
        )
    # a rotated tool from a YAML file
    R = matrix_from_rotvec([0.0, 0.0, np.pi / 2])
    (tmp_path / "tool.yaml").write_text(
        yaml.safe_dump({"T_ee_tool": {"matrix": make_transform(R, [0, 0, 0.1]).tolist()}})
    )
    code, _, err = run_cli(
        *base, "--tool-offset", str(tmp_path / "tool.yaml"), "-o", str(tmp_path / "q.csv")
    )
    assert code == 0, err
    with open(tmp_path / "q.csv", newline="") as fh:
        r = next(r for r in csv.DictReader(fh) if r["status"] == "ok")
    p_ee = transform_points(T_ee_cam, np.array([float(r[f"{a}_cam_m"]) for a in "xyz"]))
    np.testing.assert_allclose(
        [float(r[f"{a}_tool_m"]) for a in "xyz"], R.T @ (p_ee - [0, 0, 0.1]), atol=2e-6
    )
    code, _, err = run_cli("localize", "--camera", str(d / "camera.yaml"), "--depth", str(d / "depth"),
                           "--boxes", str(d / "labels"), "--tool-offset", "0,0,1", "-o", str(tmp_path / "x.csv"))  # fmt: skip
    assert_one_line_error(code, err, "--tool-offset needs --handeye")
    code, _, err = run_cli(*base, "--tool-offset", "1,2", "-o", str(tmp_path / "x.csv"))
    assert_one_line_error(code, err, "x,y,z in mm")


def test_cli_bad_tool_offset_files(tmp_path):
    """T_ee_tool files (read_transform_file, also T_imu_cam / T_ee_imu): a non-numeric
    matrix, a non-numeric translation, a non-unit quaternion are one-line errors."""
    from conftest import assert_one_line_error, run_cli

    d = tmp_path / "s"
    assert run_cli("synth", "scene", "--out", str(d), "--frames", "1", "--eye-in-hand")[0] == 0
    he = tmp_path / "he.yaml"
    he.write_text(
        "kind: handeye\nsetup: eye-in-hand\n"
        "T_ee_cam: {matrix: [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}\n"
    )
    cases = {
        "words.yaml": (
            "T_ee_tool: {matrix: [[a, b], [c, d]]}\n",
            "T_ee_tool: transform is not numeric",
        ),
        "t.yaml": (
            "T_ee_tool: {translation_m: [0, 0, x], quaternion_xyzw: [0, 0, 0, 1]}\n",
            "translation_m must be 3 numbers",
        ),
        "q.yaml": (
            "T_ee_tool: {translation_m: [0, 0, 0.1], quaternion_xyzw: [0, 0, 0, 2]}\n",
            "quaternion is not unit",
        ),
    }
    for name, (text, needle) in cases.items():
        (tmp_path / name).write_text(text)
        code, _, err = run_cli("localize", "--camera", str(d / "camera.yaml"), "--depth", str(d / "depth"),
                               "--boxes", str(d / "labels"), "--handeye", str(he),
                               "--robot-poses", str(d / "robot_poses.csv"), "--tool-offset", str(tmp_path / name),
                               "-o", str(tmp_path / "p.csv"))  # fmt: skip
        assert_one_line_error(code, err, needle)
    assert not (tmp_path / "p.csv").exists()


def test_cli_bad_handeye_files(tmp_path):
    """Hand-eye files with a missing setup or transform are one-line errors in every command
    that reads them (one reader: calibkit.handeye.read_handeye_file)."""
    from conftest import assert_one_line_error, run_cli

    d = tmp_path / "s"
    assert run_cli("synth", "scene", "--out", str(d), "--frames", "1", "--eye-in-hand")[0] == 0
    base = [
        "--camera",
        str(d / "camera.yaml"),
        "--depth",
        str(d / "depth"),
        "--boxes",
        str(d / "labels"),
    ]
    cases = {
        "nosetup.yaml": (
            "kind: handeye\nT_ee_cam: {matrix: [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}\n",
            "unknown setup",
        ),
        "nomatrix.yaml": ("kind: handeye\nsetup: eye-in-hand\n", "missing T_ee_cam"),
        "bent.yaml": (
            "kind: handeye\nsetup: eye-in-hand\nT_ee_cam: {matrix: [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}\n",
            "T_ee_cam",
        ),
        "words.yaml": (
            "kind: handeye\nsetup: eye-in-hand\nT_ee_cam: {matrix: one}\n",
            "T_ee_cam: transform is not numeric",
        ),
        "small.yaml": (
            "kind: handeye\nsetup: eye-in-hand\nT_ee_cam: {matrix: [[1,0],[0,1]]}\n",
            "shape (..., 4, 4), got shape (2, 2)",
        ),
    }
    for name, (text, needle) in cases.items():
        (tmp_path / name).write_text(text)
        code, _, err = run_cli("localize", *base, "--handeye", str(tmp_path / name), "--robot-poses",
                               str(d / "robot_poses.csv"), "-o", str(tmp_path / "p.csv"))  # fmt: skip
        assert_one_line_error(code, err, needle)
        code, _, err = run_cli(
            "evaluate",
            str(d),
            "--method",
            "sphere",
            "--handeye",
            str(tmp_path / name),
            "-o",
            str(tmp_path / "r"),
        )
        assert_one_line_error(code, err, needle)
    assert not (tmp_path / "p.csv").exists() and not (tmp_path / "r").exists()


@pytest.mark.parametrize("model", ["plumb_bob", "fisheye"])
def test_batched_weighted_centroid_equals_per_box(model):
    """A frame's boxes at once (weighted_centroid_many, what locate_boxes uses) give the
    per-box estimator's numbers and rejections: boxes of mixed sizes (one padded group
    and size groups), cut by the image border, nearly without depth; and a fisheye whose
    grid has no ray beyond its field."""
    from calibkit.camera import CameraModel
    from calibkit.detectors import Box
    from calibkit.localize import (
        _box_window,
        est_weighted_centroid,
        locate_boxes,
        weighted_centroid_many,
    )

    cam = CAM
    if model == "fisheye":
        cam = CameraModel(K=np.array([[150.0, 0, CAM.cx], [0, 150.0, CAM.cy], [0, 0, 1]]),
                          dist=[0.02, -0.01, 0.004, -0.001], model="fisheye",
                          width=CAM.width, height=CAM.height)  # fmt: skip
    rng = np.random.default_rng(12)
    n_checked = n_rejected = 0
    for _ in range(4):
        depth = render_scene_frame(CAM, rng, occlusion="moderate")["depth_m"].copy()
        depth[:60, :] = np.nan  # a band without depth: sparse boxes there are rejected
        for size_spread in ((40, 60), (8, 200)):  # one padded group / several groups
            c = rng.uniform([-30, -30], [CAM.width + 30, CAM.height + 30], (25, 2))
            s = rng.uniform(*size_spread, (25, 2))
            boxes = np.c_[c - s, c + s * rng.uniform(0.5, 1.5, (25, 1))]
            inside = []
            for b in boxes:
                try:
                    _box_window(depth, b)
                    inside.append(b)
                except InputError:
                    pass
            many = weighted_centroid_many(cam, depth, np.array(inside))
            for b, e in zip(inside, many, strict=True):
                one = est_weighted_centroid(cam, depth, b)
                assert (one.status, one.reason) == (e.status, e.reason)
                if one.status == "ok":
                    assert np.allclose(e.p_cam, one.p_cam, rtol=1e-10, atol=0)
                    assert e.spread_m == pytest.approx(one.spread_m, rel=1e-8, abs=1e-12)
                    n_checked += 1
                else:
                    n_rejected += 1
            # through locate_boxes, with boxes outside the image among them
            objs = [Box(*map(float, b), 0, 1.0) for b in boxes]
            rows = locate_boxes(cam, depth, objs, "weighted_centroid")
            for r, b in zip(rows, boxes, strict=True):
                try:
                    ref = est_weighted_centroid(cam, depth, b)
                except InputError as exc:
                    assert r.status == "rejected" and r.reason == str(exc)
                    continue
                assert r.status == ref.status and np.allclose(
                    r.p_cam, ref.p_cam, rtol=1e-10, equal_nan=True
                )
            med = locate_boxes(cam, depth, objs, "weighted_centroid", depth_reference="median")
            for r, b in zip(med, boxes, strict=True):
                if r.status == "ok":
                    ref = est_weighted_centroid(cam, depth, b, depth_reference="median")
                    assert np.allclose(r.p_cam, ref.p_cam, rtol=1e-10)
    assert n_checked > 50 and n_rejected > 3, (n_checked, n_rejected)


def test_weighted_centroid_matches_the_published_formula():
    """Against a direct float64 transcription of the estimator (Gaussian spatial weight
    σ = w/4 about the box centre times exp(-|z - z̄| / κ), z̄ the mean valid depth, rays
    from the undistorted pixel grid): agreement to 1e-6 m and the same spread."""
    from calibkit.localize import est_weighted_centroid

    rng = np.random.default_rng(5)
    depth = render_scene_frame(CAM, rng, occlusion="moderate")["depth_m"]
    g = CAM.normalized_grid
    n = 0
    for c in rng.uniform([60, 60], [CAM.width - 60, CAM.height - 60], (15, 2)):
        box = np.array([c[0] - 35.3, c[1] - 27.6, c[0] + 31.2, c[1] + 29.9])
        e = est_weighted_centroid(CAM, depth, box)
        x0, y0 = int(np.floor(box[0])), int(np.floor(box[1]))
        x1, y1 = int(np.ceil(box[2])), int(np.ceil(box[3]))
        d = depth[y0:y1, x0:x1].astype(float)
        ok = np.isfinite(d) & (d > 0)
        if e.status != "ok":
            assert ok.mean() < 0.3
            continue
        zbar = d[ok].mean()
        uu, vv = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))
        s = 0.25 * (box[2] - box[0])
        # the box is in edge coordinates; its centre pixel is the midpoint - 0.5
        ucen, vcen = 0.5 * (box[0] + box[2]) - 0.5, 0.5 * (box[1] + box[3]) - 0.5
        w = np.exp(-((uu - ucen) ** 2 + (vv - vcen) ** 2) / (2 * s * s)) * np.exp(
            -np.abs(d - zbar) / 0.025
        )
        w = np.where(ok, w, 0.0)
        z = np.where(ok, d, 0.0)
        P = np.stack([g[y0:y1, x0:x1, 0] * z, g[y0:y1, x0:x1, 1] * z, z], axis=-1)
        p = np.einsum("ij,ijk->k", w, P) / w.sum()
        spread = np.sqrt(np.einsum("ij,ij->", w, np.sum(P**2, axis=-1)) / w.sum() - p @ p)
        assert np.allclose(e.p_cam, p, atol=1e-6), (e.p_cam, p)
        assert abs(e.spread_m - spread) < 1e-5
        n += 1
    assert n >= 10


def _ray_cast_sphere(rng, cam, R: float, c: np.ndarray):
    """An unoccluded sphere in front of a far wall, rendered by exact ray casting (not
    calibkit's renderer), depth noise 1.2 mm·(z / 0.5 m)², 3 % random holes; the box is the
    silhouette's pixel bounds."""
    u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    d = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones(u.shape)], -1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    b = d @ c
    disc = b * b - (c @ c - R * R)
    hit = disc > 0
    z = np.where(hit, (b - np.sqrt(np.maximum(disc, 0))) * d[..., 2], 1.5 + 0.2 * rng.random())
    z = z + rng.normal(0, 1, z.shape) * 1.2e-3 * (z / 0.5) ** 2
    z[rng.random(z.shape) < 0.03] = np.nan
    ys, xs = np.nonzero(hit)
    return z.astype(np.float32), np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], float)


def test_sphere_on_unoccluded_fruit_as_good_as_a_plain_fit() -> None:
    """Issue 25 item 4: on unoccluded 35 mm-radius spheres at 0.3-0.7 m the sphere
    estimator was > 4 mm off on 1 box in 6 (13 mm along z: the surface split cut the limb
    off the cap, and the cap left the radius to the prior). Worst error <= 2 mm over 120
    random boxes (a robust fit of all the sphere's pixels gets < 1 mm)."""
    from calibkit.camera import CameraModel
    from calibkit.localize import est_sphere

    rng = np.random.default_rng(2025)
    K = np.array([[615.0, 0, 320], [0, 615.0, 240], [0, 0, 1]])
    cam = CameraModel(K=K, dist=np.zeros(5), model="plumb_bob", width=640, height=480)
    errs = []
    for _ in range(120):
        zc = rng.uniform(0.3, 0.7)
        u0, v0 = rng.uniform(120, 520), rng.uniform(100, 380)
        c = np.array([(u0 - cam.cx) / cam.fx * zc, (v0 - cam.cy) / cam.fy * zc, zc])
        depth, box = _ray_cast_sphere(rng, cam, 0.035, c)
        e = est_sphere(cam, depth, box, radius_m=0.035)
        assert e.status == "ok", e.reason
        errs.append(1000 * np.linalg.norm(e.p_cam - c))
    assert max(errs) <= 2.0, sorted(errs)[-5:]
    assert np.median(errs) < 0.5


def test_sphere_centre_far_from_its_surface_refused() -> None:
    """A flat face fitted with a large prior must not give an 'ok' centre several radii
    behind it (issue 25 item 4: a cube, 578 mm behind its face at a 150 mm prior)."""
    from calibkit.camera import CameraModel
    from calibkit.localize import est_sphere

    K = np.array([[615.0, 0, 320], [0, 615.0, 240], [0, 0, 1]])
    cam = CameraModel(K=K, dist=np.zeros(5), model="plumb_bob", width=640, height=480)
    rng = np.random.default_rng(4)
    depth = np.full((480, 640), 1.8, np.float32)
    depth[180:300, 260:380] = 0.5  # a flat face 0.5 m away in front of a wall
    depth += rng.normal(0, 5e-4, depth.shape).astype(np.float32)
    e = est_sphere(cam, depth, np.array([260.0, 180.0, 380.0, 300.0]), radius_m=0.15)
    if e.status == "ok":
        assert abs(e.p_cam[2] - 0.5) <= 1.5 * max(0.15, e.extra["radius_m"])


@pytest.mark.parametrize("method", ["center", "median", "roi_median", "weighted_centroid"])
def test_box_centre_convention_half_pixel(method: str, tmp_path: Path) -> None:
    """Issue 25 item 4: a YOLO label's cx·W is in edge coordinates (the image spans
    [0, W]); calibkit's pixels have the top-left pixel's centre at (0, 0). A flat disc
    centred on pixel (200, 150) must be located on that pixel's ray, not half a pixel
    right and down (+0.4 mm at 0.5 m)."""
    from calibkit.camera import CameraModel
    from calibkit.detectors import read_yolo_labels
    from calibkit.localize import ESTIMATORS

    W, H, z = 640, 480, 0.5
    K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])
    cam = CameraModel(K=K, dist=np.zeros(5), model="plumb_bob", width=W, height=H)
    v, u = np.mgrid[0:H, 0:W]
    disc = (u - 200) ** 2 + (v - 150) ** 2 <= 20**2
    depth = np.where(disc, z, np.nan).astype(np.float32)
    # the disc's pixels are 180 … 220, 130 … 170: edges [180, 221) x [130, 171)
    x0, x1, y0, y1 = 180, 221, 130, 171
    label = tmp_path / "f.txt"
    label.write_text(
        f"0 {(x0 + x1) / 2 / W:.9f} {(y0 + y1) / 2 / H:.9f} {(x1 - x0) / W:.9f} {(y1 - y0) / H:.9f}\n"
    )
    (box,) = read_yolo_labels(label, (W, H))
    e = ESTIMATORS[method](cam, depth, box.as_array())
    expect = cam.unproject([200.0, 150.0], z)
    np.testing.assert_allclose(e.p_cam, expect, atol=2e-7)
