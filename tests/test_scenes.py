"""Synthetic scenes configured like a user's setup: object shapes and sizes, depth holes
as RGB-D sensors make them, eye-to-hand cameras; and the localisation on them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import run_cli

from calibkit.synthetic import SCENE_CAMERA, render_scene_frame


@pytest.mark.parametrize("shape", ["sphere", "ellipsoid", "box"])
def test_surface_truth_is_the_first_hit_on_the_centre_ray(shape: str) -> None:
    fr = render_scene_frame(SCENE_CAMERA, np.random.default_rng(3), n_objects=3, occlusion="none",
                            shape=shape, depth_holes="none", depth_noise=(0.0, 0.0))  # fmt: skip
    for c, s, half in zip(fr["centres_cam"], fr["surface_cam"], fr["half_sizes_m"], strict=True):
        u, v = SCENE_CAMERA.project(c[None])[0]
        depth = fr["depth_m"][int(np.rint(v)), int(np.rint(u))]
        # the surface point is on the centre's ray, in front of the centre by at most the
        # largest half-size (a box corner: the half-diagonal), and the rendered depth there
        np.testing.assert_allclose(s / s[2], c / c[2], atol=1e-12)
        assert 0 < c[2] - s[2] <= np.linalg.norm(half) + 1e-9
        assert depth == pytest.approx(s[2], abs=2e-3)  # a pixel off the exact ray
    if shape == "sphere":
        np.testing.assert_allclose(fr["half_sizes_m"], fr["radii_m"][:, None].repeat(3, 1))


def test_depth_hole_levels_and_the_valid_ratio_rule(tmp_path: Path) -> None:
    """The severe level leaves boxes with under 30 % depth (rejected by name); the sphere
    estimator stays on the fruit (it used to lock onto the wall behind: 129 mm RMSE)."""
    valid = {}
    for level in ("light", "realistic", "severe"):
        out = tmp_path / level
        code, _, err = run_cli(
            "-q",
            "synth",
            "scene",
            "--out",
            str(out),
            "--frames",
            "16",
            "--depth-holes",
            level,
            "--seed",
            "8",
        )
        assert code == 0, err
        valid[level] = pd.read_csv(out / "truth.csv")["valid_depth_fraction"]
    assert valid["light"].min() > 0.5
    assert (valid["severe"] < 0.3).sum() >= 5
    assert valid["light"].median() > valid["realistic"].median() > valid["severe"].median()
    code, _, err = run_cli(
        "-q",
        "evaluate",
        str(tmp_path / "severe"),
        "-o",
        str(tmp_path / "r"),
        "--method",
        "median,sphere",
    )
    assert code == 0, err
    e = pd.read_csv(tmp_path / "r" / "errors.csv")
    sphere = e[e["method"] == "sphere"]["err_3d_mm"]
    # depth noise 1.5 mm + 1.5 mm z² at 0.4-1 m and up to 70 % occlusion: a few mm RMSE
    assert np.sqrt(np.mean(sphere**2)) < 12.0
    assert len(sphere) < 16 * 4  # some boxes were rejected for too little depth
    md = (tmp_path / "r" / "report.md").read_text()
    counts = md[md.index("## Detection counts") :]
    row = next(ln for ln in counts.splitlines() if ln.startswith("| median |"))
    assert int(row.split("|")[5]) > 0  # the median estimator's rejected count


def test_eye_to_hand_scene_evaluates_in_the_base_frame(tmp_path: Path) -> None:
    out = tmp_path / "e2h"
    code, _, err = run_cli("-q", "synth", "scene", "--out", str(out), "--eye-to-hand", "--frames", "6",
                           "--shape", "sphere", "--object-size-mm", "45", "--seed", "2")  # fmt: skip
    assert code == 0, err
    t = pd.read_csv(out / "truth.csv")
    assert {"x_base_m", "shape"} <= set(t.columns)
    assert t["radius_m"].between(0.45 * 0.045, 0.55 * 0.045).all()  # 45 mm ± 10 %
    code, _, err = run_cli("-q", "evaluate", str(out), "--handeye", str(out / "handeye_truth.yaml"),
                           "--method", "sphere", "--radius-mm", "22.5", "-o", str(tmp_path / "r"))  # fmt: skip
    assert code == 0, err
    m = pd.read_csv(tmp_path / "r" / "metrics.csv")
    r3 = float(m[(m["axis"] == "3d")]["rmse_mm"].iloc[0])
    assert r3 < 5.0  # the true fixed camera: only localisation error remains
    md = (tmp_path / "r" / "report.md").read_text()
    assert "robot base frame" in md


def test_scene_options_are_checked(tmp_path: Path) -> None:
    code, _, err = run_cli(
        "synth", "scene", "--out", str(tmp_path / "a"), "--eye-in-hand", "--eye-to-hand"
    )
    assert code == 2 and "one camera setup" in err
    code, _, err = run_cli(
        "synth", "scene", "--out", str(tmp_path / "b"), "--vibration", "slight", "--shape", "box"
    )
    assert code == 2 and "apply to scenes" in err


def test_vibration_stream_fruit_take_the_given_size(tmp_path: Path) -> None:
    """A rendered stream of 45 mm strawberries (the strawberry paper's): each fruit 45 mm
    ± 5 % (the radii the renderer used, in vibration.yaml); a points-only stream, which
    renders nothing, refuses the size and says where it goes."""
    import yaml

    d = tmp_path / "vib"
    code, _, err = run_cli("synth", "scene", "--out", str(d), "--vibration", "slight", "--duration-s", "0.5",
                           "--object-size-mm", "45", "--occlusion", "none")  # fmt: skip
    assert code == 0, err
    meta = yaml.safe_load((d / "vibration.yaml").read_text())
    D = 2000 * np.array(meta["radii_m"])
    assert np.all(np.abs(D - 45) <= 45 * 0.05 + 1e-9), D
    code, _, err = run_cli("synth", "scene", "--out", str(tmp_path / "p"), "--vibration", "slight",
                           "--points-only", "--object-size-mm", "45")  # fmt: skip
    assert code == 2 and "rendered fruit" in err and "fuse --object-size-mm" in err


@pytest.mark.parametrize("setup", ["--eye-to-hand", "--eye-in-hand"])
def test_repeated_trials_share_objects_and_camera(setup: str, tmp_path: Path) -> None:
    """--trials: the same objects (centres, sizes) and camera pose in every trial, new
    sensor noise; evaluate reports accuracy vs repeatability and mean |e| ± SE over the
    targets, recomputed here from errors.csv."""
    import cv2

    d = tmp_path / "s"
    code, out, err = run_cli("synth", "scene", "--out", str(d), "--frames", "2", "--objects", "3", "--trials", "4",
                             setup, "--shape", "ellipsoid", "--object-size-mm", "40", "--occlusion", "slight", "--seed", "9")  # fmt: skip
    assert code == 0, err
    assert "2 scenes × 4 trials" in out
    truth = pd.read_csv(d / "truth.csv", dtype={"target": str})
    assert truth["trial"].nunique() == 4
    for _, g in truth.groupby("target"):
        assert len(g) == 4  # slight occlusion: every object is seen in every trial
        for c in ("x_base_m", "y_base_m", "z_base_m", "x_cam_m", "radius_m"):
            assert np.ptp(g[c].to_numpy()) < 1e-9, c
    d0 = cv2.imread(str(d / "depth/frame_000_t0.png"), cv2.IMREAD_UNCHANGED).astype(float)
    d1 = cv2.imread(str(d / "depth/frame_000_t1.png"), cv2.IMREAD_UNCHANGED).astype(float)
    both = (d0 > 0) & (d1 > 0)
    assert both.mean() > 0.5 and 0 < np.mean(d0[both] != d1[both])  # same scene, new noise
    if setup == "--eye-in-hand":
        rp = pd.read_csv(d / "robot_poses.csv", comment="#")
        num = rp.select_dtypes("number").to_numpy()
        assert np.ptp(num[:4], axis=0).max() < 1e-12 and np.ptp(num[3:5], axis=0).max() > 1e-3
    code, _, err = run_cli("evaluate", str(d), "--handeye", str(d / "handeye_truth.yaml"), "--method",
                           "sphere,median", "--radius-mm", "20", "-o", str(tmp_path / "r"))  # fmt: skip
    assert code == 0, err
    md = (tmp_path / "r" / "report.md").read_text()
    assert "Repeated trials" in md
    rep = pd.read_csv(tmp_path / "r" / "repeatability.csv")
    assert set(rep["method"]) == {"sphere", "median"}  # no pooled "all": the methods share targets
    errs = pd.read_csv(tmp_path / "r" / "errors.csv", dtype={"target": str})
    s = errs[errs["method"] == "sphere"]
    per = s.assign(a=s["err_x_mm"].abs()).groupby("target")["a"].mean()
    row = rep[(rep["method"] == "sphere") & (rep["axis"] == "x")].iloc[0]
    assert (
        int(row["n_targets"]) == len(per) >= 5
    )  # an ellipsoid seen edge-on may be refused as flat
    assert row["target_mae_mm"] == pytest.approx(per.mean(), abs=1e-3)
    assert row["target_mae_se_mm"] == pytest.approx(per.std(ddof=1) / np.sqrt(len(per)), abs=1e-3)


def test_mount_distance_and_detector_confidence(tmp_path: Path) -> None:
    """--mount puts the camera on the given true mount (robot poses · T_ee_cam = the
    camera pose); --distance-m bounds the objects' range; labels carry a confidence that
    falls with occlusion, so --min-confidence rejects the hidden ones by name."""
    from calibkit.io import read_poses_csv, read_yaml

    he = tmp_path / "he"
    code, _, err = run_cli(
        "synth",
        "handeye",
        "--setup",
        "eye-in-hand",
        "--out",
        str(he),
        "--stations",
        "5",
        "--seed",
        "2",
    )
    assert code == 0, err
    X = np.array(read_yaml(he / "truth.yaml")["T_ee_cam"])
    d = tmp_path / "s"
    code, _, err = run_cli("synth", "scene", "--out", str(d), "--eye-in-hand", "--mount", str(he / "truth.yaml"),
                           "--distance-m", "0.5,0.6", "--frames", "8", "--seed", "4")  # fmt: skip
    assert code == 0, err
    np.testing.assert_allclose(
        np.array(read_yaml(d / "handeye_truth.yaml")["T_ee_cam"]["matrix"]), X, atol=1e-6
    )
    truth = pd.read_csv(d / "truth.csv")
    rob = read_poses_csv(d / "robot_poses.csv").by_id()
    for _, r in truth.iterrows():
        p_cam = np.array([r["x_cam_m"], r["y_cam_m"], r["z_cam_m"]])
        assert (
            0.5 - 1e-6 <= np.linalg.norm(p_cam) <= 0.6 + 0.05
            or 0.5 - 1e-6 <= p_cam[2] <= 0.6 + 1e-6
        )
        T_bc = rob[r["frame"]] @ X
        p_base = T_bc @ np.append(p_cam, 1.0)
        assert np.allclose(p_base[:3], [r["x_base_m"], r["y_base_m"], r["z_base_m"]], atol=2e-6)
    conf, occ = [], []
    for _, r in truth.iterrows():
        lines = (d / "labels" / f"{r['frame']}.txt").read_text().split("\n")
        conf.append(float(lines[int(r["box"])].split()[5]))
        occ.append(r["occlusion_fraction"])
    conf, occ = np.array(conf), np.array(occ)
    assert conf[occ < 0.1].mean() > 0.85 and conf[occ > 0.5].mean() < conf[occ < 0.1].mean() - 0.2
    code, _, err = run_cli("localize", "--camera", str(d / "camera.yaml"), "--depth", str(d / "depth"), "--boxes",
                           str(d / "labels"), "--min-confidence", "0.6", "-o", str(tmp_path / "p.csv"))  # fmt: skip
    assert code == 0, err
    pts = pd.read_csv(tmp_path / "p.csv")
    low = pts["confidence"] < 0.6
    assert low.any() and (pts.loc[low, "status"] != "ok").all()
    assert pts.loc[low, "reason"].str.contains("confidence").all()
    for bad, needle in (("0.05,0.3", "0.1 <= MIN"), ("0.5,2.0", "MAX <= 1.5"), ("x", "MIN,MAX")):
        code, _, err = run_cli("synth", "scene", "--out", str(tmp_path / "b"), "--distance-m", bad)
        assert code == 2 and needle in err, err
    code, _, err = run_cli(
        "synth", "scene", "--out", str(tmp_path / "b"), "--mount", str(he / "truth.yaml")
    )
    assert code == 2 and "--eye-in-hand or --eye-to-hand" in err, err
    code, _, err = run_cli(
        "synth",
        "scene",
        "--out",
        str(tmp_path / "b"),
        "--eye-to-hand",
        "--mount",
        str(he / "truth.yaml"),
    )
    assert code == 2 and "eye-to-hand" in err, err


@pytest.mark.parametrize("occlusion", ["slight", "moderate", "severe"])
def test_sphere_is_not_fooled_by_tilted_leaves(occlusion: str, tmp_path: Path) -> None:
    """Tilted planar leaves in front (and behind), neighbours' leaves across the box: the
    sphere estimator picks the curved surface (3D RMSE <= 0.3x weighted_centroid's, median
    <= 3 mm; benchmarks/occluded_sphere.py measures 0.02-0.05x on 9 unseen sets); a box
    with only flat surfaces is refused by name, not located on a leaf."""
    d = tmp_path / "s"
    code, _, err = run_cli("synth", "scene", "--out", str(d), "--leaves", "tilted", "--occlusion", occlusion,
                           "--frames", "5", "--object-size-mm", "70", "--distance-m", "0.3,0.7", "--seed", "21")  # fmt: skip
    assert code == 0, err
    code, _, err = run_cli(
        "evaluate",
        str(d),
        "--method",
        "weighted_centroid,sphere",
        "--radius-mm",
        "35",
        "-o",
        str(tmp_path / "r"),
    )
    assert code == 0, err
    e = pd.read_csv(tmp_path / "r" / "errors.csv")
    rmse = {m: float(np.sqrt(np.mean(g["err_3d_mm"] ** 2))) for m, g in e.groupby("method")}
    assert rmse["sphere"] <= 0.3 * rmse["weighted_centroid"], rmse
    assert float(np.median(e[e["method"] == "sphere"]["err_3d_mm"])) <= 3.0
    assert len(e[e["method"] == "sphere"]) >= 0.9 * len(pd.read_csv(d / "truth.csv"))


def test_a_box_holding_only_a_leaf_is_refused_by_name() -> None:
    """A tilted plane filling the box (a leaf, the fruit hidden) is not fitted as a fruit."""
    from calibkit.localize import est_sphere

    cam = SCENE_CAMERA
    W, H = cam.size
    rays = np.concatenate([cam.normalized_grid, np.ones((H, W, 1))], axis=-1)
    n = np.array([np.sin(0.25), 0.0, np.cos(0.25)])
    depth = (0.45 * n[2]) / (rays @ n)  # a plane through (0, 0, 0.45) tilted 0.25 rad
    depth = depth + np.random.default_rng(0).normal(0, 0.0005, depth.shape)
    e = est_sphere(cam, depth, [280, 200, 360, 280], radius_m=0.035)
    assert e.status == "rejected" and ("flat" in e.reason or "fits a sphere" in e.reason)


def test_touching_fruit() -> None:
    """--touching: fruit placed against another one, centres R1 + R2 apart."""
    import numpy as np

    from calibkit.synthetic import SCENE_CAMERA, render_scene_frame

    rng = np.random.default_rng(5)
    fr = render_scene_frame(SCENE_CAMERA, rng, n_objects=4, occlusion="slight", touching=1.0,
                            touch_rng=np.random.default_rng(6), distance_m=(0.5, 0.8))  # fmt: skip
    c = np.asarray(fr["layout"]["centres_cam"])
    r = np.asarray(fr["layout"]["radii"])
    assert len(c) >= 2
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    s = r[:, None] + r[None]
    assert np.any(np.isclose(d, s, rtol=1e-9) & ~np.eye(len(c), dtype=bool))
    assert np.all(
        d[~np.eye(len(c), dtype=bool)] >= s[~np.eye(len(c), dtype=bool)] - 1e-9
    )  # never inside each other
