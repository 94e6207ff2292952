"""Stream hand-eye σ that survive errors correlated in time (issue 25 item 2): board-pose
streams with a random-walk drift (a tracker's, in the camera frame, or a SLAM
trajectory's, in its world), rates drawn at random; the validated σ must cover the error
as a 95 % interval does (χ²₃ on the three translation components)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import run_cli
from test_posestream import _streams

from calibkit.geometry import make_transform, matrix_from_rotvec, quat_xyzw_from_matrix
from calibkit.handeye import PLAUSIBLE_RESIDUAL, calibrate_handeye
from calibkit.posestream import stations_from_streams
from calibkit.workflows import _stream_sigma

CHI3_95 = 2.7955  # sqrt of the chi-square (3 dof) 95 % quantile


def drifting_stream(seed: int) -> tuple:
    """A robot stopping at 12 poses; the board stream drifts as a random walk of
    0.5-3 mm/√s and 0.02-0.1 °/√s, in the camera frame (even seeds) or the board's (odd)."""
    rng = np.random.default_rng(7000 + seed)
    setup = ("eye-in-hand", "eye-to-hand")[(seed // 2) % 2]
    tr, Tr, tc, N, truth = _streams(setup, seed, offset=rng.uniform(-0.2, 0.2))
    qt, qr = rng.uniform(0.5, 3.0) * 1e-3, np.radians(rng.uniform(0.02, 0.1))
    dt = np.diff(tc, prepend=tc[0])
    wt = np.cumsum(rng.normal(0, 1, (len(tc), 3)) * qt * np.sqrt(dt)[:, None], axis=0)
    wr = np.cumsum(rng.normal(0, 1, (len(tc), 3)) * qr * np.sqrt(dt)[:, None], axis=0)
    D = np.array([make_transform(matrix_from_rotvec(a), b) for a, b in zip(wr, wt, strict=True)])
    N = D @ N if seed % 2 == 0 else N @ D
    return setup, tr, Tr, tc, N, truth


def _z(seed: int) -> tuple[float, float]:
    """|e/σ| over the translation components: with the per-station σ and the stream's."""
    setup, tr, Tr, tc, N, truth = drifting_stream(seed)
    ss = stations_from_streams(tr, Tr, tc, N)
    res = calibrate_handeye(list(ss.stations), setup=setup, max_residual=PLAUSIBLE_RESIDUAL)
    e = 1000 * (res.camera_pose.T[:3, 3] - truth["X"][:3, 3])
    before = np.array(res.std_validated_translation_mm or res.std_translation_mm)
    res2, ss2 = _stream_sigma(setup, tr, Tr, tc, N, ss, res)
    after = np.array(res2.std_validated_translation_mm)
    assert ss2.uncertainty is not None and ss2.uncertainty.offset_sigma_s is not None
    assert np.all(after >= before - 1e-12)
    return float(np.linalg.norm(e / before)), float(np.linalg.norm(e / after))


def test_drift_sigma_covers_what_the_station_sigma_missed() -> None:
    z = np.array([_z(s) for s in range(4)])
    # the per-station σ misses the drift on most of these streams; the stream σ covers it
    assert (z[:, 0] > CHI3_95).sum() >= 2, z
    assert (z[:, 1] <= 1.5 * CHI3_95).all(), z


@pytest.mark.slow
def test_drift_sigma_coverage_on_50_streams() -> None:
    """Measured (2026-12-21, with the 1e-6 residual-consensus threshold): 0.84, 0.92 and
    0.92 on the blocks of streams 0-49, 50-99, 100-149 (0.89 over the 150; the per-station
    σ: 0.48-0.52), |e/σ| RMS 1.02-1.08; nominal 0.95. This block is the weakest; the
    guard sits below it by the binomial spread of 50 streams (σ of the share ≈ 0.045)."""
    z = np.array([_z(s) for s in range(50)])
    assert (z[:, 1] <= CHI3_95).mean() >= 0.78, np.sort(z[:, 1])
    assert 0.7 <= np.sqrt(np.mean(z[:, 1] ** 2) / 3) <= 1.4


def _tum(path: Path, t: np.ndarray, T: np.ndarray) -> Path:
    q = quat_xyzw_from_matrix(T[:, :3, :3])
    rows = [
        " ".join([f"{ti:.6f}", *(f"{v:.9f}" for v in (*Ti[:3, 3], *qi))])
        for ti, Ti, qi in zip(t, T, q, strict=True)
    ]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_stream_result_file_holds_the_clock_and_its_sigma(tmp_path: Path) -> None:
    setup, tr, Tr, tc, N, _ = drifting_stream(0)
    out = tmp_path / "he.yaml"
    code, text, err = run_cli(
        "handeye",
        "stream",
        "--setup",
        setup,
        "--robot-stream",
        str(_tum(tmp_path / "r.tum", tr, Tr)),
        "--target-stream",
        str(_tum(tmp_path / "b.tum", tc, N)),
        "-o",
        str(out),
    )
    assert code == 0, err
    doc = yaml.safe_load(out.read_text())
    s = doc["stream"]
    assert s["clock_offset_estimated"] and abs(s["clock_offset_s"]) < 0.25
    assert 0 < s["clock_offset_sigma_s"] < 0.05
    assert s["error_model"]["random_walk_translation_mm_per_sqrt_s"] > 0
    assert " ± " in text and "ms" in text
