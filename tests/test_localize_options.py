"""Localisation as the papers define it: the published weighted-centroid formula (d̄ the
mean of the valid depths) with σ, κ and d̄ as options, box filters, and the σ × κ sweep."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import assert_one_line_error, run_cli

from calibkit.detectors import Box
from calibkit.localize import BoxFilter, est_weighted_centroid, locate_boxes
from calibkit.synthetic import SCENE_CAMERA


def _reference(
    depth: np.ndarray, box: np.ndarray, sigma_frac: float, kappa: float, mean: bool
) -> np.ndarray:
    """The published formula, pixel by pixel: w = exp(−r²/2σ²) exp(−|d − d̄|/κ)."""
    x0, y0, x1, y1 = (int(v) for v in box)
    uc, vc = (box[0] + box[2]) / 2 - 0.5, (box[1] + box[3]) / 2 - 0.5  # edge coordinates
    valid = [
        (u, v, depth[v, u])
        for v in range(y0, y1)
        for u in range(x0, x1)
        if np.isfinite(depth[v, u])
    ]
    ds = np.array([d for *_, d in valid])
    dbar = ds.mean() if mean else np.median(ds)
    sigma = sigma_frac * (box[2] - box[0])
    num, den = np.zeros(3), 0.0
    for u, v, d in valid:
        w = np.exp(-((u - uc) ** 2 + (v - vc) ** 2) / (2 * sigma**2)) * np.exp(
            -abs(d - dbar) / kappa
        )
        num += w * SCENE_CAMERA.unproject([u, v], d)
        den += w
    return num / den


@pytest.mark.parametrize("reference", ["mean", "median"])
@pytest.mark.parametrize("sigma_frac, kappa", [(0.25, 0.025), (0.6, 0.01)])
def test_weighted_centroid_is_the_published_formula(
    reference: str, sigma_frac: float, kappa: float
) -> None:
    rng = np.random.default_rng(5)
    depth = np.full((480, 640), np.nan, np.float32)
    box = np.array([300.0, 200.0, 340.0, 236.0])
    # a fruit at 0.6 m with a leaf at 0.55 m over its left third, 20 % holes
    d = 0.6 + 0.004 * rng.normal(size=(36, 40))
    d[:, :13] = 0.55
    d[rng.random(d.shape) < 0.2] = np.nan
    depth[200:236, 300:340] = d
    got = est_weighted_centroid(SCENE_CAMERA, depth, box, sigma_frac=sigma_frac, kappa_m=kappa,
                                depth_reference=reference, min_valid_ratio=0.1)  # fmt: skip
    np.testing.assert_allclose(
        got.p_cam, _reference(depth, box, sigma_frac, kappa, reference == "mean"), atol=1e-6
    )


def test_the_depth_reference_matters_under_occlusion() -> None:
    rng = np.random.default_rng(1)
    depth = np.full((480, 640), np.nan, np.float32)
    d = 0.7 + 0.002 * rng.normal(size=(40, 40))
    d[:, :22] = 0.64  # a leaf over more than half of the box
    depth[100:140, 100:140] = d
    box = np.array([100.0, 100.0, 140.0, 140.0])
    mean = est_weighted_centroid(SCENE_CAMERA, depth, box).p_cam[2]
    median = est_weighted_centroid(SCENE_CAMERA, depth, box, depth_reference="median").p_cam[2]
    assert median < 0.65 < mean  # the median is the leaf's depth; the mean sits between


def test_box_filters_reject_with_the_reason() -> None:
    depth = np.full((480, 640), 0.8, np.float32)
    boxes = [
        Box(10, 10, 60, 60, conf=0.3),
        Box(100, 100, 120, 120, conf=0.9),
        Box(200, 200, 260, 260, conf=0.9),
    ]
    out = locate_boxes(
        SCENE_CAMERA,
        depth,
        boxes,
        "median",
        box_filter=BoxFilter(min_confidence=0.4, min_area_px=1500),
    )
    assert [r.status for r in out] == ["rejected", "rejected", "ok"]
    assert "confidence 0.30 < 0.4" in out[0].reason and "area 400 px < 1500" in out[1].reason
    far = locate_boxes(
        SCENE_CAMERA, depth, boxes[2:], "median", box_filter=BoxFilter(max_depth_m=0.5)
    )
    assert far[0].status == "rejected" and "depth 0.80 m > 0.5 m" in far[0].reason
    assert out[2].confidence == pytest.approx(0.9) and out[2].box_px is not None


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("s") / "scene"
    code, _, err = run_cli(
        "-q",
        "synth",
        "scene",
        "--out",
        str(out),
        "--frames",
        "6",
        "--occlusion",
        "severe",
        "--seed",
        "3",
    )
    assert code == 0, err
    return out


def test_localize_writes_confidence_and_box_size(scene: Path, tmp_path: Path) -> None:
    code, _, err = run_cli("-q", "localize", "--camera", str(scene / "camera.yaml"), "--depth", str(scene / "depth"),
                           "--boxes", str(scene / "labels"), "--method", "weighted_centroid", "--kappa-mm", "15",
                           "--sigma-frac", "0.4", "--depth-reference", "median", "--min-area-px", "3000",
                           "-o", str(tmp_path / "p.csv"))  # fmt: skip
    assert code == 0, err
    p = pd.read_csv(tmp_path / "p.csv")
    assert {"confidence", "box_w_px", "box_h_px", "class"} <= set(p.columns)
    small = p["box_w_px"] * p["box_h_px"] < 3000
    assert (p.loc[small, "status"] == "rejected").all() and small.any()


def test_sweep_finds_the_grid_minimum(scene: Path, tmp_path: Path) -> None:
    code, out, err = run_cli("evaluate", str(scene), "--method", "weighted_centroid", "--truth", "surface",
                             "--sweep", "sigma=0.1:0.5:0.2,kappa_mm=10:30:10", "-o", str(tmp_path / "r"))  # fmt: skip
    assert code == 0, err
    t = pd.read_csv(tmp_path / "r" / "sweep.csv")
    assert len(t) == 3 * 3 and set(t["sigma_frac"]) == {0.1, 0.3, 0.5}
    best = t.loc[t["rmse_3d_mm"].idxmin()]
    assert f"sigma_frac = {best['sigma_frac']:g}, kappa_mm = {best['kappa_mm']:g}" in out
    # the grid point of the default options equals the plain evaluation at those options
    code, _, err = run_cli("-q", "evaluate", str(scene), "--method", "weighted_centroid", "--truth", "surface",
                           "--sigma-frac", "0.3", "--kappa-mm", "20", "-o", str(tmp_path / "plain"))  # fmt: skip
    m = pd.read_csv(tmp_path / "plain" / "metrics.csv")
    plain = float(m[m["axis"] == "3d"]["rmse_mm"].iloc[0])
    row = t[(t["sigma_frac"] == 0.3) & (t["kappa_mm"] == 20)]
    assert float(row["rmse_3d_mm"].iloc[0]) == pytest.approx(plain, rel=1e-4)
    assert (tmp_path / "r" / "sweep.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "spec, words",
    [
        ("gamma=1:2:1", "unknown parameter"),
        ("sigma=0.5:0.1:0.1", "start <= stop"),
        ("sigma=a", "name=start:stop:step"),
    ],
)
def test_bad_sweeps(scene: Path, tmp_path: Path, spec: str, words: str) -> None:
    code, _, err = run_cli(
        "evaluate",
        str(scene),
        "--method",
        "weighted_centroid",
        "--sweep",
        spec,
        "-o",
        str(tmp_path / "r"),
    )
    assert_one_line_error(code, err, words)


def test_sweep_takes_one_method(scene: Path, tmp_path: Path) -> None:
    code, _, err = run_cli(
        "evaluate", str(scene), "--sweep", "sigma=0.1:0.2:0.1", "-o", str(tmp_path / "r")
    )
    assert_one_line_error(code, err, "one --method")
