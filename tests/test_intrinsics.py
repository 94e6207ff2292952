"""Intrinsics against ground truth: recovery within the reported σ, honest σ, outliers,
fixed parameters, models, degenerate data, agreement with cv2.calibrateCamera."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import REPO

from calibkit.camera import CameraModel
from calibkit.detect import ViewObservation
from calibkit.errors import DegenerateError
from calibkit.geometry import make_transform, matrix_from_rotvec, transform_points
from calibkit.intrinsics import CalibrationOptions, calibrate, calibrate_opencv
from calibkit.synthetic import synthetic_observations
from calibkit.targets import load_target

CHECKER = load_target(REPO / "targets" / "checkerboard_9x6_25mm.yaml")
CAM = CameraModel(
    K=np.array([[910.0, 0, 643.2], [0, 908.5, 358.9], [0, 0, 1]]),
    dist=[-0.12, 0.09, 4e-4, -3e-4, -0.02],
    model="plumb_bob",
    width=1280,
    height=720,
)
FAST = CalibrationOptions(cross_validation_folds=0, model_check=False)
# OpenCV's estimator: every corner weighted alike (no per-view noise weights).
UNWEIGHTED = dataclasses.replace(FAST, view_weights=False)
NOISE = 0.2


def _truth_vec(cam):
    return np.array([cam.fx, cam.fy, cam.cx, cam.cy])


def test_recovers_truth_within_3_sigma_and_noise_comes_back(rng):
    obs, _ = synthetic_observations(CAM, CHECKER, 20, rng, noise_px=NOISE)
    res = calibrate(obs, CAM.size)
    est = res.params[:4]
    sig = np.array([res.std[k] for k in ("fx", "fy", "cx", "cy")])
    assert np.all(np.abs(est - _truth_vec(CAM)) < 3 * sig), (est - _truth_vec(CAM), sig)
    # Residual σ̂ ≈ injected σ (dof-corrected estimate: within a few %).
    assert res.sigma_px == pytest.approx(NOISE, rel=0.05)
    assert not res.rejected_views and len(res.rejected_corners) == 0
    assert res.cross_validation["folds"] == 5 and res.cross_validation[
        "heldout_rms_px"
    ] == pytest.approx(NOISE * np.sqrt(2), rel=0.15)


@pytest.mark.parametrize("model", ["plumb_bob", "fisheye"])
def test_cross_validation_folds_are_full_refits(rng, model):
    """Each fold's intrinsics (warm-started from a Gauss–Newton step) equal an independent
    calibration of the training views, and the held-out RMS equals the one computed with
    poses fitted to those intrinsics by OpenCV's PnP."""
    import cv2

    cam = CAM
    if model == "fisheye":
        cam = dataclasses.replace(
            CAM, model="fisheye", dist=np.array([-0.02, 0.01, -0.003, 0.0005])
        )
    obs, _ = synthetic_observations(cam, CHECKER, 15, rng, noise_px=NOISE)
    # Unweighted: an independent calibration of the training views would estimate the
    # views' noise weights from those views alone, the fold uses the all-view weights.
    opts = CalibrationOptions(model=model, model_check=False, view_weights=False)
    res = calibrate(obs, cam.size, options=opts)
    cv = res.cross_validation
    assert not res.rejected_corners and cv["folds"] == 5
    idx = np.arange(len(obs))
    held = []
    for f in range(5):
        test = idx[f::5]
        ref = calibrate(
            [obs[i] for i in idx if i not in test],
            cam.size,
            options=dataclasses.replace(opts, cross_validation_folds=0),
        )
        assert not ref.rejected_corners
        # Converged to 0.01σ (the LM's stopping rule) on both sides.
        assert cv["fx_px"][f] == pytest.approx(ref.camera.fx, abs=0.02 * res.std["fx"])
        assert cv["fy_px"][f] == pytest.approx(ref.camera.fy, abs=0.02 * res.std["fy"])
        for i in test:
            o = obs[i]
            und = ref.camera.undistort_points(o.image_points)
            _, rv, tv = cv2.solvePnP(o.object_points, und, ref.camera.K, None)
            rv, tv = cv2.solvePnPRefineLM(o.object_points, und, ref.camera.K, None, rv, tv)
            Xc = transform_points(
                make_transform(matrix_from_rotvec(rv.ravel()), tv.ravel()), o.object_points
            )
            held.append(np.sum((ref.camera.project(Xc) - o.image_points) ** 2, axis=1))
    # PnP on undistorted points minimises a slightly different error: agree to 1 %.
    assert cv["heldout_rms_px"] == pytest.approx(np.sqrt(np.mean(np.concatenate(held))), rel=0.01)


def test_sigma_is_honest_over_seeded_sets():
    """Over 24 seeded sets the true error lies within 3σ for >= 95 % of fx, fy, cx, cy."""
    inside, total, z = 0, 0, []
    for seed in range(24):
        rng = np.random.default_rng(1000 + seed)
        obs, _ = synthetic_observations(CAM, CHECKER, 15, rng, noise_px=NOISE)
        res = calibrate(obs, CAM.size, options=FAST)
        sig = np.array([res.std[k] for k in ("fx", "fy", "cx", "cy")])
        e = (res.params[:4] - _truth_vec(CAM)) / sig
        z.append(e)
        inside += int(np.sum(np.abs(e) < 3))
        total += 4
    assert inside / total >= 0.95
    # And σ is not inflated either: the normalised errors have spread ≈ 1.
    assert 0.7 < np.std(np.concatenate(z)) < 1.3


def test_matches_opencv_on_same_observations(rng):
    obs, _ = synthetic_observations(CAM, CHECKER, 15, rng, noise_px=NOISE)
    res = calibrate(obs, CAM.size, options=UNWEIGHTED)
    cv_cam, cv_rms, _ = calibrate_opencv(obs, CAM.size)
    assert res.rms_px == pytest.approx(cv_rms, abs=1e-6)
    assert np.allclose(res.camera.K, cv_cam.K, atol=1e-3)
    assert np.allclose(res.camera.dist, cv_cam.dist, atol=1e-5)


def _corrupt(obs, rng):
    out = list(obs)
    # Two views shifted by 6 px (a mis-detection), and 10 single corners off by 4-8 px.
    for i in (3, 11):
        v = out[i]
        out[i] = dataclasses.replace(v, image_points=v.image_points + np.array([6.0, -4.0]))
    v = out[5]
    pts = v.image_points.copy()
    idx = rng.choice(len(pts), 10, replace=False)
    pts[idx] += rng.uniform(4, 8, (10, 2)) * rng.choice([-1, 1], (10, 2))
    out[5] = dataclasses.replace(v, image_points=pts)
    return out, set(idx.tolist())


def test_outliers_rejected_and_listed(rng):
    obs, _ = synthetic_observations(CAM, CHECKER, 20, rng, noise_px=NOISE)
    clean = calibrate(obs, CAM.size, options=FAST)
    bad, idx = _corrupt(obs, rng)
    res = calibrate(bad, CAM.size, options=FAST)
    # The shifted views are inconsistent with the rest only through their pose; a rigid
    # image shift is nearly a pose change, so they may survive: what matters is the estimate.
    rejected_ids = {c["id"] for c in res.rejected_corners if c["view"] == "view_05"}
    assert idx <= rejected_ids
    assert all(c["residual_px"] > 5 * res.sigma_px for c in res.rejected_corners)
    sig = np.array([clean.std[k] for k in ("fx", "fy", "cx", "cy")])
    assert np.all(np.abs(res.params[:4] - clean.params[:4]) < 2 * sig)


def test_bad_view_rejected(rng):
    obs, _ = synthetic_observations(CAM, CHECKER, 15, rng, noise_px=NOISE)
    v = obs[4]
    # A view whose corners are scrambled in a non-rigid way (wrong lattice): reject it whole.
    pts = v.image_points + rng.normal(0, 3.0, v.image_points.shape)
    obs[4] = dataclasses.replace(v, image_points=pts)
    res = calibrate(obs, CAM.size, options=FAST)
    assert [r["name"] for r in res.rejected_views] == ["view_04"]
    assert (
        "outliers" in res.rejected_views[0]["reason"] or "median" in res.rejected_views[0]["reason"]
    )
    assert any("view_04" in w for w in res.warnings)


def test_fixed_parameters(rng):
    cam = CAM.with_(
        dist=[-0.12, 0.09, 0, 0, 0], K=np.array([[910.0, 0, 643.2], [0, 910.0, 358.9], [0, 0, 1]])
    )
    obs, _ = synthetic_observations(cam, CHECKER, 15, rng, noise_px=NOISE)
    res = calibrate(
        obs,
        cam.size,
        options=dataclasses.replace(FAST, fix_k3=True, zero_tangential=True, fix_aspect=True),
    )
    k = dict(zip(res.param_names, res.params, strict=True))
    assert k["k3"] == 0 and k["p1"] == 0 and k["p2"] == 0 and k["fx"] == k["fy"]
    assert res.std["k3"] == 0 and res.std["p1"] == 0
    assert abs(k["fx"] - 910.0) < 3 * res.std["fx"]


@pytest.mark.parametrize(
    "model,dist",
    [
        ("rational", [0.25, -0.05, 4e-4, -3e-4, 0.0, 0.45, 0.0, 0.0]),
        ("fisheye", [0.04, -0.01, 0.004, -0.001]),
    ],
)
def test_other_models(rng, model, dist):
    K = np.array([[500.0, 0, 640.5], [0, 499.0, 360.2], [0, 0, 1]])
    cam = CameraModel(K=K, dist=dist, model=model, width=1280, height=720)
    obs, _ = synthetic_observations(cam, CHECKER, 20, rng, noise_px=NOISE, distance_m=(0.25, 0.6))
    res = calibrate(obs, cam.size, options=dataclasses.replace(FAST, model=model))
    sig = np.array([res.std[k] for k in ("fx", "fy", "cx", "cy")])
    assert np.all(np.abs(res.params[:4] - _truth_vec(cam)) < 4 * sig)
    assert res.sigma_px == pytest.approx(NOISE, rel=0.08)
    # Projection agrees with the truth within its reported uncertainty, on the interior of
    # the uncertainty grid (the outer ring is extrapolated: no corners there).
    pu = res.projection_uncertainty
    uv = np.stack(np.meshgrid(np.linspace(0, 1279, 9), np.linspace(0, 719, 7)), -1)[
        1:-1, 1:-1
    ].reshape(-1, 2)
    P = cam.unproject(uv, pu["distance_m"])
    diff = np.linalg.norm(res.camera.project(P) - uv, axis=1)
    tol = 4 * pu["grid_px"][1:-1, 1:-1].reshape(-1) + 0.02
    ok = np.isfinite(diff) & np.isfinite(tol)
    assert ok.mean() > 0.5 and np.all(diff[ok] < tol[ok])
    if not ok.all():  # the fitted model folds over inside the image: calibkit must say so
        assert any("folds over" in w for w in res.warnings)


def test_fewer_than_three_views(rng):
    obs, _ = synthetic_observations(CAM, CHECKER, 2, rng)
    with pytest.raises(DegenerateError, match="2 usable view"):
        calibrate(obs, CAM.size)


def test_all_frontal_views_degenerate(rng):
    P = CHECKER.object_points()
    obs = []
    for i in range(8):
        T = make_transform(
            matrix_from_rotvec([0, 0, rng.uniform(-0.3, 0.3)]),
            [rng.uniform(-0.15, 0.0), rng.uniform(-0.1, 0.0), rng.uniform(0.5, 0.9)],
        )
        uv = CAM.project(transform_points(T, P)) + rng.normal(0, NOISE, (len(P), 2))
        obs.append(
            ViewObservation(
                name=f"f{i}",
                ids=CHECKER.point_ids(),
                image_points=uv,
                object_points=P,
                image_size=CAM.size,
                method="synthetic",
            )
        )
    with pytest.raises(DegenerateError, match="parallel to the image plane"):
        calibrate(obs, CAM.size)


def test_coverage_and_tilt_warnings(rng):
    obs, _ = synthetic_observations(
        CAM, CHECKER, 12, rng, noise_px=NOISE, tilt_deg=(3, 12), distance_m=(0.9, 1.2)
    )
    res = calibrate(obs, CAM.size, options=FAST)
    text = " ".join(res.warnings)
    assert "largest board tilt" in text
    assert "empty" in text
    assert res.coverage["empty_fraction"] > 0.25


def test_model_check_flags_missing_k3(rng):
    cam = CAM.with_(
        dist=[-0.3, 0.12, 0, 0, -0.05],
        K=np.array([[600.0, 0, 640.5], [0, 600.0, 360.5], [0, 0, 1]]),
    )
    obs, _ = synthetic_observations(cam, CHECKER, 20, rng, noise_px=0.1, distance_m=(0.25, 0.5))
    res = calibrate(
        obs, cam.size, options=CalibrationOptions(fix_k3=True, cross_validation_folds=0)
    )
    assert res.model_check["verdict"].startswith("k3 needed")
    assert any("k3 needed" in w for w in res.warnings)


def test_projection_uncertainty_reported(rng):
    obs, _ = synthetic_observations(CAM, CHECKER, 15, rng, noise_px=NOISE)
    res = calibrate(obs, CAM.size, options=FAST)
    pu = res.projection_uncertainty
    assert 0 < pu["centre_px"] < pu["max_px"] < 5
    d = res.to_dict()
    assert d["std"]["fx"] == res.std["fx"] and "per_view_rms_px" in d


@pytest.mark.parametrize("seed", [31, 32])
def test_wide_fisheye_periphery_kept_and_sigma_honest(tmp_path, seed):
    """Stand-in for the real ~185° fisheye sets: a rendered 800x503 Kannala-Brandt camera
    (intrinsics and k1..k4 drawn at random within a real lens's ranges), boards held close
    so the periphery is covered. The outer corners are kept (rejection ≤ 1 %, no view
    dropped) and fx, fy, cx, cy land within their validated 3σ."""
    import dataclasses as dc

    from calibkit.detect import detect_images, list_images
    from calibkit.synthetic import INTRINSICS_PRESETS, make_intrinsics_dataset

    rng = np.random.default_rng(seed)
    fx = rng.uniform(260, 320)
    cam = CameraModel(
        K=np.array([[fx, 0, 400 + rng.uniform(-8, 8)], [0, fx * rng.uniform(0.995, 1.005), 251.5 + rng.uniform(-8, 8)], [0, 0, 1]]),
        dist=[rng.uniform(-0.05, 0.03), rng.uniform(-0.03, 0.01), rng.uniform(-0.005, 0.008), rng.uniform(-0.002, 0.002)],
        model="fisheye", width=800, height=503,
    )  # fmt: skip
    preset = dc.replace(INTRINSICS_PRESETS["fisheye"], camera=cam)
    make_intrinsics_dataset(tmp_path, CHECKER, rng, preset=preset)
    det = detect_images(list_images(tmp_path / "images"), CHECKER)
    res = calibrate(det.views, det.image_size, options=CalibrationOptions(model="fisheye"))
    n_corners = sum(len(v.ids) for v in det.views)
    assert len(res.rejected_corners) <= 0.01 * n_corners and not res.rejected_views
    assert len(det.views) >= 14
    truth = {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy}
    for k, t in truth.items():
        got = res.params[res.param_names.index(k)]
        assert abs(got - t) < 3 * res.std_validated[k], (k, got, t, res.std_validated[k])
    assert abs(res.params[0] / cam.fx - 1) < 0.003
