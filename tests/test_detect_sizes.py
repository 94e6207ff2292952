"""Boards of another size than the spec's, and the sector detector on the board's box
(issue 25 item 3: a wrong board refused quickly; a board larger than the spec never
calibrated from its sub-lattices)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli

from calibkit.camera import CameraModel
from calibkit.detect import (
    _find_classic,
    _pattern_continues,
    _sector_corners,
    detect_images,
    lattice_rms_px,
    list_images,
)
from calibkit.geometry import transform_points
from calibkit.synthetic import INTRINSICS_PRESETS, make_intrinsics_dataset
from calibkit.targets import TargetSpec


def _board(cols: int, rows: int, square: float = 0.02) -> TargetSpec:
    return TargetSpec(
        type="checkerboard",
        name=f"cb{cols}x{rows}",
        inner_corners=(cols, rows),
        square_size_m=square,
    )


@pytest.fixture(scope="module")
def big_board_set(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """8 photo-like views of a 12x9 board."""
    d = tmp_path_factory.mktemp("big")
    truth = make_intrinsics_dataset(
        d, _board(12, 9), np.random.default_rng(4), preset="photo", n_views=8
    )
    return d, truth


def test_a_board_larger_than_the_spec_is_refused_without_searching_every_image(
    big_board_set,
) -> None:
    d, _ = big_board_set
    det = detect_images(list_images(d / "images"), _board(9, 6))
    codes = [f.code for f in det.failures]
    assert not det.views, [v.name for v in det.views]  # never a 9x6 sub-lattice of it
    wrong = [f.reason for f in det.failures if f.code in ("lattice_mismatch", "wrong_board_size")]
    assert len(wrong) >= 3 and all("12x9" in w or "larger than the spec" in w for w in wrong), wrong
    assert codes.count("skipped") >= 2  # the search stopped once the answer was known


def test_the_cli_names_the_size_in_view(big_board_set, tmp_path: Path) -> None:
    d, _ = big_board_set
    spec = tmp_path / "b.yaml"
    spec.write_text(
        "kind: target\ntype: checkerboard\nname: b\ninner_corners: [9, 6]\nsquare_size_m: 0.02\n"
    )
    code, _, err = run_cli("intrinsics", "--target", str(spec), "--images", str(d / "images"), "-o",
                           str(tmp_path / "c.yaml"))  # fmt: skip
    assert_one_line_error(code, err, "at least 12x9 inner corners", "inner_corners")
    assert not (tmp_path / "c.yaml").exists()


def test_a_smaller_whole_board_is_named(big_board_set) -> None:
    d, _ = big_board_set
    det = detect_images(list_images(d / "images"), _board(14, 10))
    assert not det.views
    assert any(f.code == "wrong_board_size" and "12x9" in f.reason for f in det.failures), [
        f.reason for f in det.failures
    ]


def test_pattern_continues_beyond_a_sub_lattice(big_board_set) -> None:
    """On the true corners: a 9x6 window of the 12x9 board continues on the sides where
    corners remain; the whole 12x9 lattice does not continue anywhere."""
    d, truth = big_board_set
    cam = CameraModel.from_dict(truth["camera"])
    spec = _board(12, 9)
    hits = whole = 0
    for k, v in enumerate(truth["views"][:6]):
        gray = cv2.imread(str(d / "images" / f"{v['name']}.jpg"), cv2.IMREAD_GRAYSCALE)
        uv = cam.project(
            transform_points(np.array(v["T_cam_target"]), spec.object_points())
        ).reshape(9, 12, 2)
        grid = (
            np.stack(np.meshgrid(np.arange(9), np.arange(6)), axis=-1).reshape(-1, 2).astype(float)
        )
        sub = uv[1:7, 1:10].reshape(-1, 2)  # corners remain on every side
        hits += _pattern_continues(gray, grid, sub, 9, 6) is not None
        g12 = (
            np.stack(np.meshgrid(np.arange(12), np.arange(9)), axis=-1).reshape(-1, 2).astype(float)
        )
        whole += _pattern_continues(gray, g12, uv.reshape(-1, 2), 12, 9) is not None
        del k
    assert hits == 6 and whole == 0, (hits, whole)


@pytest.mark.parametrize("preset", ["clean", "photo", pytest.param("hard", marks=pytest.mark.slow)])
def test_right_size_boards_are_never_called_another_size(preset: str, tmp_path: Path) -> None:
    spec = _board(9, 6, 0.025)
    n = None if preset == "hard" else 10  # hard: its 24 views, 12 of them defocused, glared or cut
    make_intrinsics_dataset(tmp_path, spec, np.random.default_rng(11), preset=preset, n_views=n)
    det = detect_images(list_images(tmp_path / "images"), spec)
    wrong = [f.reason for f in det.failures if f.code in ("wrong_board_size", "lattice_mismatch")]
    assert wrong == [] and len(det.views) >= (12 if preset == "hard" else 7), len(det.views)


def test_real_photos_are_never_called_another_size(shared_datasets: Path) -> None:
    imgs = sorted((shared_datasets / "opencv_chessboard_left_right").glob("left*.jpg"))
    det = detect_images(imgs, _board(9, 6, 0.025))
    assert [
        f.code for f in det.failures if f.code in ("wrong_board_size", "lattice_mismatch")
    ] == []
    assert len(det.views) == len(imgs)


def test_sector_detector_on_the_board_box_is_as_good_as_on_the_whole_image(tmp_path: Path) -> None:
    """Same lattice noise (within 15 % over the set) and the same corners within a pixel;
    the sector detector samples at random, so single corners differ slightly."""
    make_intrinsics_dataset(
        tmp_path, _board(9, 6, 0.025), np.random.default_rng(3), preset="photo", n_views=8
    )
    grid = np.stack(np.meshgrid(np.arange(9), np.arange(6)), axis=-1).reshape(-1, 2).astype(float)
    box, full, diff = [], [], []
    for f in list_images(tmp_path / "images"):
        gray = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        ok, c = _find_classic(gray, (9, 6), first=True)
        if not ok:
            continue
        a, b = _sector_corners(gray, (9, 6), c.reshape(-1, 2)), _sector_corners(gray, (9, 6), None)
        assert a is not None and b is not None
        box.append(lattice_rms_px(grid, a))
        full.append(lattice_rms_px(grid, b))
        diff.append(np.median(np.linalg.norm(a - b, axis=1)))
    assert len(box) >= 6
    assert abs(np.mean(box) / np.mean(full) - 1) < 0.15, (box, full)
    assert np.median(diff) < 0.1, diff


def test_photo_preset_is_jpeg_with_its_draws_in_the_truth(tmp_path: Path) -> None:
    truth = make_intrinsics_dataset(
        tmp_path, _board(9, 6, 0.025), np.random.default_rng(0), preset="photo", n_views=3
    )
    assert sorted(p.suffix for p in (tmp_path / "images").iterdir()) == [".jpg"] * 3
    ph = truth["views"][0]["photo"]
    assert 0.5 <= ph["defocus_sigma_px"] <= 1.8 and 75 <= ph["jpeg_quality"] <= 95
    assert INTRINSICS_PRESETS["photo"].photo
