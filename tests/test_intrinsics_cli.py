"""calibkit intrinsics / synth intrinsics end to end, and every bad-input path."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest
from conftest import REPO, assert_one_line_error, run_cli

from calibkit.camera import CameraModel, load_camera_document
from calibkit.io import read_yaml
from calibkit.synthetic import IntrinsicsPreset, make_intrinsics_dataset
from calibkit.targets import load_target

TARGET = REPO / "targets" / "checkerboard_9x6_25mm.yaml"
CAM = CameraModel(
    K=np.array([[640.0, 0, 322.1], [0, 639.0, 238.2], [0, 0, 1]]),
    dist=[-0.1, 0.05, 3e-4, -2e-4, 0.0],
    model="plumb_bob",
    width=640,
    height=480,
)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth")
    preset = IntrinsicsPreset(camera=CAM, n_views=14, distance_m=(0.3, 0.6))
    truth = make_intrinsics_dataset(
        out, load_target(TARGET), np.random.default_rng(21), preset=preset
    )
    return out, truth


def test_end_to_end_recovers_truth_and_writes_report(tmp_path, dataset):
    data, _truth = dataset
    out = tmp_path / "camera.yaml"
    code, stdout, err = run_cli(
        "intrinsics",
        "--target",
        str(TARGET),
        "--images",
        str(data / "images"),
        "-o",
        str(out),
        "--report",
        str(tmp_path / "rep"),
    )
    assert code == 0, err
    cam, doc = load_camera_document(out)
    assert doc["kind"] == "camera" and doc["rms_px"] < 0.2 and doc["std"]["fx"] > 0
    assert "command" in doc and "inputs_sha256" in doc
    for k, true in zip(("fx", "fy", "cx", "cy"), (CAM.fx, CAM.fy, CAM.cx, CAM.cy), strict=True):
        assert abs(getattr(cam, k) - true) < 3 * doc["std"][k] + 0.05, (
            k,
            getattr(cam, k),
            true,
            doc["std"][k],
        )
    for f in (
        "report.md",
        "report.html",
        "per_view_error.png",
        "residuals.png",
        "coverage.png",
        "uncertainty.png",
        "undistorted_sample.png",
        "per_view.csv",
    ):
        assert (tmp_path / "rep" / f).is_file(), f
    assert "fx = " in stdout and "± " in stdout
    html = (tmp_path / "rep" / "report.html").read_text()
    assert "data:image/png;base64," in html and "<table>" in html


def test_synth_cli_writes_truth(tmp_path):
    code, _out, err = run_cli(
        "--quiet",
        "synth",
        "intrinsics",
        "--out",
        str(tmp_path / "s"),
        "--views",
        "3",
        "--seed",
        "2",
    )
    assert code == 0, err
    t = read_yaml(tmp_path / "s" / "truth.yaml")
    assert t["kind"] == "synth_intrinsics" and len(t["views"]) == 3
    assert len(list((tmp_path / "s" / "images").glob("*.png"))) == 3


def test_empty_folder(tmp_path):
    (tmp_path / "empty").mkdir()
    code, _, err = run_cli(
        "intrinsics",
        "--target",
        str(TARGET),
        "--images",
        str(tmp_path / "empty"),
        "-o",
        str(tmp_path / "c.yaml"),
    )
    assert_one_line_error(code, err, "no images found")
    assert not (tmp_path / "c.yaml").exists()


def test_corrupt_images_listed_and_too_few_views(tmp_path, dataset):
    data, _ = dataset
    imgs = tmp_path / "imgs"
    imgs.mkdir()
    for p in sorted((data / "images").glob("*.png"))[:2]:
        shutil.copy(p, imgs / p.name)
    (imgs / "corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\ngarbage")
    code, _, err = run_cli(
        "intrinsics", "--target", str(TARGET), "--images", str(imgs), "-o", str(tmp_path / "c.yaml")
    )
    assert_one_line_error(
        code,
        err,
        "2 usable view(s)",
        "need at least 3",
        "1 failed detection",
        "corrupt: cannot read image",
    )
    assert not (tmp_path / "c.yaml").exists()


def test_corrupt_image_is_reported_not_fatal(tmp_path, dataset):
    data, _ = dataset
    imgs = tmp_path / "imgs"
    shutil.copytree(data / "images", imgs)
    (imgs / "zz_corrupt.jpg").write_bytes(b"\xff\xd8\xff\xe0 not a jpeg")
    code, out, err = run_cli(
        "intrinsics",
        "--target",
        str(TARGET),
        "--images",
        str(imgs),
        "-o",
        str(tmp_path / "c.yaml"),
    )
    assert code == 0, err
    assert "image zz_corrupt: not used: cannot read image" in out
    doc = read_yaml(tmp_path / "c.yaml")
    assert {
        "image": "zz_corrupt",
        "reason": "cannot read image (missing, corrupt or not an image)",
    } in doc["detection_failures"]


def test_wrong_board_size_in_spec(tmp_path, dataset):
    data, _ = dataset
    spec = tmp_path / "wrong.yaml"
    spec.write_text(
        "kind: target\ntype: checkerboard\ninner_corners: [10, 7]\nsquare_size_m: 0.025\n"
    )
    imgs = tmp_path / "imgs"
    imgs.mkdir()
    for p in sorted((data / "images").glob("*.png"))[:4]:
        shutil.copy(p, imgs / p.name)
    code, _, err = run_cli(
        "intrinsics", "--target", str(spec), "--images", str(imgs), "-o", str(tmp_path / "c.yaml")
    )
    assert_one_line_error(
        code, err, "wrong board size", "has 9x6 inner corners, the spec says 10x7"
    )
    assert not (tmp_path / "c.yaml").exists()


def test_all_frontal_views(tmp_path):
    from calibkit.geometry import make_transform, matrix_from_rotvec
    from calibkit.synthetic import BoardRenderer

    spec = load_target(TARGET)
    r = BoardRenderer(CAM, spec)
    rng = np.random.default_rng(0)
    imgs = tmp_path / "imgs"
    imgs.mkdir()
    for i in range(5):
        T = make_transform(
            matrix_from_rotvec([0, 0, rng.uniform(-0.2, 0.2)]),
            [rng.uniform(-0.14, -0.1), rng.uniform(-0.1, -0.07), rng.uniform(0.45, 0.6)],
        )
        cv2.imwrite(str(imgs / f"f{i}.png"), r.render(T, rng))
    code, _, err = run_cli(
        "intrinsics",
        "--target",
        str(TARGET),
        "--images",
        str(imgs),
        "-o",
        str(tmp_path / "c.yaml"),
        "--report",
        str(tmp_path / "rep"),
    )
    assert_one_line_error(code, err, "parallel to the image plane")
    assert not (tmp_path / "c.yaml").exists() and not (tmp_path / "rep").exists()


def test_bad_output_extension(tmp_path, dataset):
    data, _ = dataset
    code, _, err = run_cli(
        "intrinsics",
        "--target",
        str(TARGET),
        "--images",
        str(data / "images"),
        "-o",
        str(tmp_path / "c.txt"),
    )
    assert_one_line_error(code, err, "camera files end in")


def test_detector_option(tmp_path, dataset):
    """--detector classic finds what a plain findChessboardCorners script finds; the
    default also keeps a board cut by the image border, as a partial board."""
    data, _ = dataset
    imgs = tmp_path / "imgs"
    shutil.copytree(data / "images", imgs)
    cut = cv2.imread(str(sorted(imgs.glob("*.png"))[0]), cv2.IMREAD_GRAYSCALE)
    x = int(np.median(np.nonzero(cut < 60)[1]))  # through the board's dark squares
    cut[:, x:] = 128
    cv2.imwrite(str(imgs / "zz_cut.png"), cut)
    views = {}
    for det in ("auto", "classic"):
        out = tmp_path / f"{det}.yaml"
        code, _, err = run_cli("-q", "intrinsics", "--target", str(TARGET), "--images", str(imgs),
                               "-o", str(out), "--detector", det)  # fmt: skip
        assert code == 0, err
        views[det] = read_yaml(out)["n_views"]
    n = len(list((data / "images").glob("*.png")))
    assert views == {"auto": n + 1, "classic": n}, views
    code, _, err = run_cli("intrinsics", "--target", str(TARGET), "--images", str(imgs),
                           "-o", str(tmp_path / "x.yaml"), "--detector", "fast")  # fmt: skip
    assert code == 2 and "fast" in err
