"""Detection on rendered images with known corner positions."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from conftest import REPO

from calibkit.camera import CameraModel
from calibkit.detect import (
    DetectionFailure,
    DetectOptions,
    ViewObservation,
    detect_image,
    detect_images,
    lattice_rms_px,
    list_images,
)
from calibkit.errors import InputError
from calibkit.geometry import make_transform, matrix_from_rotvec, transform_points
from calibkit.synthetic import BoardRenderer, random_board_pose
from calibkit.targets import load_target

CAM = CameraModel(
    K=np.array([[620.0, 0, 321.3], [0, 619.0, 238.7], [0, 0, 1]]),
    dist=[-0.15, 0.08, 3e-4, -2e-4, -0.01],
    model="plumb_bob",
    width=640,
    height=480,
)
CHECKER = load_target(REPO / "targets" / "checkerboard_9x6_25mm.yaml")
CHARUCO = load_target(REPO / "targets" / "charuco_5x7_40mm_20mm_6x6_250.yaml")


@pytest.fixture(scope="module")
def renderers():
    return {"checker": BoardRenderer(CAM, CHECKER), "charuco": BoardRenderer(CAM, CHARUCO)}


def _write(tmp_path, name, img):
    p = tmp_path / f"{name}.png"
    cv2.imwrite(str(p), img)
    return p


def _truth(spec, T, ids):
    return CAM.project(transform_points(T, spec.object_points(ids)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_checkerboard_corners_accurate(tmp_path, renderers, seed):
    rng = np.random.default_rng(seed)
    T = random_board_pose(CHECKER, CAM, rng, distance_m=(0.35, 0.6))
    img = renderers["checker"].render(T, rng, noise_sigma=1.0, blur_sigma_px=0.7)
    obs = detect_image(_write(tmp_path, "v", img), CHECKER)
    assert isinstance(obs, ViewObservation)
    err = np.linalg.norm(obs.image_points - _truth(CHECKER, T, obs.ids), axis=1)
    # Sub-pixel corners on a rendered board (noise 1 grey level): well under 0.2 px.
    assert np.sqrt(np.mean(err**2)) < 0.1 and err.max() < 0.3
    assert obs.lattice_rms_px < 0.1
    assert 1.0 < obs.edge_width_px < 4.0


def test_subpixel_window_chosen_by_lattice_noise(tmp_path, renderers):
    """Choosing the cornerSubPix window per image (the one whose corners fit the lattice
    best) beats the fixed quarter-spacing window and is close to the best window in
    hindsight, over eight rendered views."""
    quarter = DetectOptions(subpix_fractions=(0.25,), max_subpix_window=7)
    sq = {"auto": [], "quarter": [], "best": []}
    for seed in range(8):
        rng = np.random.default_rng(40 + seed)
        T = random_board_pose(CHECKER, CAM, rng, distance_m=(0.35, 0.7))
        p = _write(
            tmp_path,
            f"w{seed}",
            renderers["checker"].render(T, rng, noise_sigma=1.0, blur_sigma_px=0.7),
        )
        per_win = []
        for name, opts in [("auto", DetectOptions()), ("quarter", quarter)] + [
            (f"w{w}", DetectOptions(subpix_window=w)) for w in (3, 5, 7, 9)
        ]:
            obs = detect_image(p, CHECKER, options=opts)
            assert isinstance(obs, ViewObservation)
            e2 = float(
                np.mean(np.sum((obs.image_points - _truth(CHECKER, T, obs.ids)) ** 2, axis=1))
            )
            if name in sq:
                sq[name].append(e2)
            else:
                per_win.append(e2)
        sq["best"].append(min([*per_win, sq["auto"][-1], sq["quarter"][-1]]))
    rms = {k: np.sqrt(np.mean(v)) for k, v in sq.items()}
    assert rms["auto"] < 0.9 * rms["quarter"], rms
    assert rms["auto"] < 1.1 * rms["best"], rms


def test_checkerboard_orientation_canonical_under_half_turn(tmp_path, renderers):
    """A board rolled by 180° still gives corner 0 next to the black outer square."""
    rng = np.random.default_rng(5)
    base = make_transform(matrix_from_rotvec([0.3, -0.2, 0.0]), [-0.1, -0.06, 0.55])
    centre = CHECKER.object_points().mean(axis=0)
    for roll in (0.0, np.pi - 0.2, np.pi + 0.3):
        Rz = matrix_from_rotvec([0, 0, roll])
        T = base.copy()
        T[:3, :3] = base[:3, :3] @ Rz
        T[:3, 3] = base[:3, :3] @ centre + base[:3, 3] - T[:3, :3] @ centre
        obs = detect_image(
            _write(tmp_path, f"r{roll:.1f}", renderers["checker"].render(T, rng)), CHECKER
        )
        assert isinstance(obs, ViewObservation)
        err = np.linalg.norm(obs.image_points - _truth(CHECKER, T, obs.ids), axis=1)
        assert err.max() < 0.5, f"roll {np.degrees(roll):.0f}°: ordering flipped"


def test_partial_checkerboard_kept_with_local_ids(tmp_path, renderers):
    rng = np.random.default_rng(11)
    for _ in range(20):
        T = random_board_pose(
            CHECKER, CAM, rng, visible_fraction=(0.55, 0.8), distance_m=(0.3, 0.5)
        )
        obs = detect_image(_write(tmp_path, "p", renderers["checker"].render(T, rng)), CHECKER)
        if isinstance(obs, ViewObservation):
            break
    assert (
        isinstance(obs, ViewObservation)
        and obs.local_ids
        and obs.method == "checkerboard_sb_partial"
    )
    assert 12 <= obs.n_points < CHECKER.n_points
    # The local lattice is a rigid, congruent copy of part of the board: distances agree.
    d_obs = np.linalg.norm(obs.object_points[:, None] - obs.object_points[None], axis=-1)
    all_truth = CAM.project(transform_points(T, CHECKER.object_points()))
    match = [int(np.argmin(np.linalg.norm(all_truth - p, axis=1))) for p in obs.image_points]
    P = CHECKER.object_points()[match]
    assert np.allclose(d_obs, np.linalg.norm(P[:, None] - P[None], axis=-1), atol=1e-9)
    assert np.linalg.norm(obs.image_points - all_truth[match], axis=1).max() < 0.5


def test_partial_lattice_does_not_depend_on_the_rng_state(tmp_path, renderers):
    """The sector detector grows partial lattices from random samples: for this view it
    finds 3x4 or 9x4 corners depending on OpenCV's RNG state. Detection seeds it and
    keeps the larger of two tries, so the result is the same whatever ran before."""
    rng = np.random.default_rng(15)
    T = random_board_pose(CHECKER, CAM, rng, visible_fraction=(0.55, 0.8), distance_m=(0.3, 0.5))
    p = _write(tmp_path, "p15", renderers["checker"].render(T, rng))
    seen = []
    for prior in range(6):
        cv2.setRNGSeed(prior)
        obs = detect_image(p, CHECKER)
        assert isinstance(obs, ViewObservation) and obs.local_ids
        seen.append(obs.image_points)
    assert all(np.array_equal(seen[0], s) for s in seen[1:])
    assert len(seen[0]) >= 30  # the 9x4 lattice less the corners at the image border


def test_blurred_image_rejected_with_reason(tmp_path, renderers):
    rng = np.random.default_rng(3)
    T = random_board_pose(CHECKER, CAM, rng, distance_m=(0.4, 0.5))
    obs = detect_image(
        _write(tmp_path, "b", renderers["checker"].render(T, rng, blur_sigma_px=4.0)), CHECKER
    )
    assert isinstance(obs, DetectionFailure) and "blurred: edge width" in obs.reason


def test_wrong_board_size_not_found(tmp_path, renderers):
    rng = np.random.default_rng(4)
    T = random_board_pose(CHECKER, CAM, rng)
    p = _write(tmp_path, "w", renderers["checker"].render(T, rng))
    wrong = load_target(REPO / "targets" / "checkerboard_9x6_25mm.yaml")
    import dataclasses

    wrong = dataclasses.replace(wrong, inner_corners=(10, 7))
    obs = detect_image(p, wrong, options=DetectOptions(allow_partial=False))
    assert isinstance(obs, DetectionFailure) and "not found" in obs.reason


def test_charuco_partial_and_accurate(tmp_path, renderers):
    rng = np.random.default_rng(7)
    T = random_board_pose(CHARUCO, CAM, rng, visible_fraction=(0.5, 0.8), distance_m=(0.35, 0.6))
    obs = detect_image(_write(tmp_path, "c", renderers["charuco"].render(T, rng)), CHARUCO)
    assert isinstance(obs, ViewObservation) and not obs.local_ids
    assert 6 <= obs.n_points < CHARUCO.n_points
    err = np.linalg.norm(obs.image_points - _truth(CHARUCO, T, obs.ids), axis=1)
    assert err.max() < 0.5


def test_corrupt_and_missing_images(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    obs = detect_image(bad, CHECKER)
    assert isinstance(obs, DetectionFailure) and "cannot read image" in obs.reason
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match="no images found"):
        list_images(empty)
    with pytest.raises(InputError, match="no images match"):
        list_images(str(tmp_path / "*.jpg"))
    with pytest.raises(InputError, match="no such folder"):
        list_images(tmp_path / "nope")


def test_parallel_matches_serial_and_reports_size_mismatch(tmp_path, renderers):
    rng = np.random.default_rng(8)
    paths = []
    for i in range(4):
        T = random_board_pose(CHECKER, CAM, rng)
        paths.append(_write(tmp_path, f"v{i}", renderers["checker"].render(T, rng)))
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((240, 320), np.uint8))
    paths.append(small)
    ser = detect_images(paths, CHECKER, n_jobs=1)
    par = detect_images(paths, CHECKER, n_jobs=2)
    assert [v.name for v in ser.views] == [v.name for v in par.views] == ["v0", "v1", "v2", "v3"]
    for a, b in zip(ser.views, par.views, strict=True):
        assert np.array_equal(a.image_points, b.image_points)
    assert len(par.failures) == 1 and par.failures[0].name == "small"


def test_lattice_noise_estimate():
    rng = np.random.default_rng(0)
    g = np.stack(np.meshgrid(np.arange(9), np.arange(6)), axis=-1).reshape(-1, 2).astype(float)
    H = np.array([[40.0, 3.0, 100.0], [-2.0, 38.0, 80.0], [1e-3, 2e-3, 1.0]])
    p = np.c_[g, np.ones(len(g))] @ H.T
    p = p[:, :2] / p[:, 2:]
    est = [lattice_rms_px(g, p + rng.normal(0, 0.1, p.shape)) for _ in range(50)]
    assert np.mean(est) == pytest.approx(0.1, rel=0.15)
    assert lattice_rms_px(g, p) < 0.01  # perspective alone is absorbed


BIG_CAM = CameraModel(
    K=np.array([[2250.0, 0, 962.0], [0, 2249.0, 601.0], [0, 0, 1]]),
    dist=[-0.09, 0.12, 3e-4, -2e-4, -0.03],
    model="plumb_bob",
    width=1928,
    height=1208,
)


@pytest.fixture(scope="module")
def big_board(tmp_path_factory):
    """One rendered 1928x1208 view of a 28x17 board (10 mm squares) and its truth."""
    from calibkit.targets import TargetSpec

    spec = TargetSpec(
        type="checkerboard", name="cb28x17", inner_corners=(28, 17), square_size_m=0.010
    )
    rng = np.random.default_rng(7)
    T = random_board_pose(spec, BIG_CAM, rng, distance_m=(0.35, 0.45))
    img = BoardRenderer(BIG_CAM, spec).render(T, rng, noise_sigma=1.0, blur_sigma_px=0.8)
    p = tmp_path_factory.mktemp("big") / "big.png"
    cv2.imwrite(str(p), img)
    truth = BIG_CAM.project(transform_points(T, spec.object_points(np.arange(28 * 17))))
    return spec, p, img, truth


def test_large_board_corners_accurate(big_board):
    spec, p, _, truth = big_board
    obs = detect_image(p, spec)
    assert isinstance(obs, ViewObservation) and obs.method == "checkerboard_classic"
    err = np.linalg.norm(obs.image_points - truth, axis=1)
    assert np.sqrt(np.mean(err**2)) < 0.05 and err.max() < 0.2


@pytest.mark.parametrize("blur", [0.8, 2.0])
def test_large_board_edge_width_from_patches_matches_whole_region(big_board, monkeypatch, blur):
    import calibkit.detect as det

    _, _, img, truth = big_board
    g = cv2.GaussianBlur(img, (0, 0), blur)
    patches = det.edge_width_px(g, truth)
    monkeypatch.setattr(det, "EDGE_FULL_ROI_PIXELS", float("inf"))
    whole = det.edge_width_px(g, truth)
    assert abs(patches / whole - 1) < 0.03, (patches, whole)
