"""Intrinsics on public images with published reference values (../shared/datasets)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from calibkit.detect import DetectOptions, ViewObservation, detect_image, detect_images
from calibkit.intrinsics import CalibrationOptions, calibrate, calibrate_opencv
from calibkit.targets import TargetSpec

pytestmark = pytest.mark.shared

# OpenCV modules/python/test/test_calibration.py (SOURCE.md, reference R1)
R1_RMS = 0.196334638034
R1_K = (532.80992189, 532.93346422, 342.4952186, 233.8879292)


def _left(shared):
    return sorted((shared / "opencv_chessboard_left_right").glob("left*.jpg"))


def test_opencv_chessboard_classic_way_reproduces_published(shared_datasets):
    """The OpenCV test's procedure: classic detector, cornerSubPix (5,5) (30, 0.1), unit squares, flags 0."""
    files = _left(shared_datasets)
    assert len(files) == 13
    unit = TargetSpec(type="checkerboard", name="unit", inner_corners=(9, 6), square_size_m=1.0)
    det = detect_images(
        files,
        unit,
        options=DetectOptions(
            detector="classic", subpix_window=5, subpix_criteria=(30, 0.1), max_edge_width_px=100
        ),
    )
    assert len(det.views) == 13 and not det.failures
    cam, rms, _ = calibrate_opencv(det.views, det.image_size)
    assert abs(rms - R1_RMS) < 0.005
    for got, ref in zip((cam.fx, cam.fy, cam.cx, cam.cy), R1_K, strict=True):
        assert abs(got - ref) / ref < 0.002
    # calibkit's own solver on the same corners lands on the same optimum.
    res = calibrate(
        det.views,
        det.image_size,
        options=CalibrationOptions(cross_validation_folds=0, model_check=False, view_weights=False),
    )
    assert res.rms_px == pytest.approx(rms, abs=1e-6)
    assert np.allclose(res.params[:4], [cam.fx, cam.fy, cam.cx, cam.cy], atol=1e-3)


def test_opencv_chessboard_calibkit_pipeline_agrees_within_3_sigma(shared_datasets):
    spec = TargetSpec(type="checkerboard", name="cb", inner_corners=(9, 6), square_size_m=0.025)
    det = detect_images(_left(shared_datasets), spec)
    assert len(det.views) == 13
    res = calibrate(det.views, det.image_size)
    for k, ref in zip(("fx", "fy", "cx", "cy"), R1_K, strict=True):
        got = res.params[res.param_names.index(k)]
        assert abs(got - ref) < 3 * res.std[k], (k, got, ref, res.std[k])
    assert res.rms_px < R1_RMS  # better corners than the classic pipeline


GOLD_SPECS = {
    "singlemarkersoriginal.jpg": lambda d: TargetSpec(
        type="aruco_grid",
        markers=(25, 10),
        marker_size_m=0.05,
        marker_separation_m=0.01,
        dictionary="DICT_6X6_250",
    ),
    "gboriginal.jpg": lambda d: TargetSpec(
        type="aruco_grid",
        markers=(5, 7),
        marker_size_m=0.04,
        marker_separation_m=0.01,
        dictionary=str(d / "tutorial_dict.yml"),
    ),
    "choriginal.jpg": lambda d: TargetSpec(
        type="aruco_grid",
        markers=(5, 4),
        marker_size_m=0.02,
        marker_separation_m=0.02,
        dictionary="DICT_6X6_250",
    ),
    "chocclusion_original.jpg": lambda d: TargetSpec(
        type="aruco_grid",
        markers=(5, 4),
        marker_size_m=0.02,
        marker_separation_m=0.02,
        dictionary="DICT_6X6_250",
    ),
}


@pytest.mark.parametrize("image", sorted(GOLD_SPECS))
@pytest.mark.parametrize("refinement,tol", [("none", 1.0), ("subpix", 2.0)])
def test_aruco_gold_corners(shared_datasets, image, refinement, tol):
    d = shared_datasets / "opencv_aruco_charuco"
    gold = json.loads((d / "reference_gold_corners.json").read_text())[image]
    obs = detect_image(
        d / image, GOLD_SPECS[image](d), options=DetectOptions(marker_refinement=refinement)
    )
    assert isinstance(obs, ViewObservation)
    found = sorted({int(i) // 4 for i in obs.ids})
    assert found == sorted(gold["ids"])
    for mid, c in gold["corners"].items():
        sel = obs.ids // 4 == int(mid)
        # Gold = OpenCV's unrefined corners (integers, test tolerance 1 px); sub-pixel
        # refinement moves them by up to ~2 px on these small markers.
        assert np.abs(obs.image_points[sel] - np.array(c, float).reshape(4, 2)).max() <= tol + 1e-6


def test_charuco_views_calibrate(shared_datasets):
    d = shared_datasets / "opencv_aruco_charuco"
    spec = TargetSpec(
        type="charuco",
        squares=(5, 7),
        square_size_m=0.04,
        marker_size_m=0.02,
        dictionary="DICT_6X6_250",
    )
    det = detect_images(sorted(d.glob("img_0*.jpg")), spec)
    assert [v.n_points for v in det.views] == [24, 24, 24, 24]
    res = calibrate(det.views, det.image_size)
    # Published: RMS 0.1823, fx 452.5, fy 456.8, cx 317.7, cy 277.8 — loose (4 near-frontal views; SOURCE.md B).
    assert abs(res.rms_px - 0.18234905535936044) < 0.01
    assert (
        abs(res.camera.fx - 452.51) / 452.51 < 0.03 and abs(res.camera.fy - 456.77) / 456.77 < 0.03
    )
    # The principal point of 4 near-frontal views is poorly determined (σ_cy ≈ 9 px):
    # agreement within the reported 3σ (calibkit weights the views by their noise, OpenCV does not).
    assert abs(res.camera.cx - 317.70) < 3 * res.std["cx"]
    assert abs(res.camera.cy - 277.75) < 3 * res.std["cy"]
    assert any("only 4 views" in w for w in res.warnings)


# ros_fisheye_mono/SOURCE.md: the ROS fisheye calibrator (reference_ost.yaml) and the PR's
# cv2.fisheye.calibrate run (test_undistort.py): fx, fy, cx, cy.
FISHEYE_REFS = ((290.05, 289.39, 399.94, 273.89), (290.0610, 289.1595, 399.7119, 274.1985))


def test_fisheye_mono_within_1_percent_with_honest_sigma(shared_datasets):
    """A ~185° fisheye, hand-held 8x6 board: the outer corners in the periphery carry the
    distortion and are not outliers; the views disagree beyond their corner noise, so the
    equal-weight fit is used and the validated σ covers the published values."""
    files = sorted((shared_datasets / "ros_fisheye_mono" / "images").glob("*.png"))
    assert len(files) == 24
    spec = TargetSpec(type="checkerboard", name="fe", inner_corners=(8, 6), square_size_m=0.108)
    det = detect_images(files, spec)
    res = calibrate(det.views, det.image_size, options=CalibrationOptions(model="fisheye"))
    assert len(res.rejected_corners) <= 5 and not res.rejected_views
    assert res.sigma_scale > 1.0 and any("equal weights" in w for w in res.warnings)
    assert not any("folds over" in w for w in res.warnings)  # a 182° lens is not a fold
    v = res.std_validated
    for ref in FISHEYE_REFS:
        for k, r in zip(("fx", "fy", "cx", "cy"), ref, strict=True):
            got = res.params[res.param_names.index(k)]
            if k in ("fx", "fy"):
                assert abs(got - r) / r < 0.01, (k, got, r)
            else:
                assert abs(got - r) < 3.0, (k, got, r)
            assert abs(got - r) < 3 * v[k], (k, got, r, v[k])
    from calibkit.camera import field_of_view_deg

    assert 175 < field_of_view_deg(res.camera)[0] < 190
