"""The vision–IMU papers' cascade, exactly (issue 26 A): the α-weighted plain window over
the IMU-compensated points, its output fed to a constant-velocity Kalman filter
(``--weights published --filter-input window``). Checked against a transcription written
here in the textbook's matrix form (6-state F, Q, H; nothing shared with calibkit's
scalar recursion), to 1e-9 m."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from calibkit.fusion import FusionOptions, ImuStream, fuse_points
from calibkit.synthetic import vibration_points, vibration_stream

Q, R, K, V0, GATE = 2e-4, 0.003, 8, 0.5, 16.27


def _fused(level: str, seed: int, **opts: object):
    rng = np.random.default_rng(seed)
    st = vibration_stream(level, rng, duration_s=8.0, fps=float(rng.uniform(15, 30)))
    Tn0 = st["T_base_cam_nominal"]
    targets = np.array(
        [
            Tn0[:3, :3] @ c + Tn0[:3, 3]
            for c in rng.uniform([-0.1, -0.08, 0.45], [0.1, 0.08, 0.8], (2, 3))
        ]
    )
    pts = vibration_points(st, targets, rng, outlier_fraction=0.0)
    n = len(pts["t_s"])
    i = st["imu"]
    params = FusionOptions(window=K, weights="published", q_m2_s3=Q, r_m=R, **opts)
    return fuse_points(
        pts["frame"].astype(str), pts["t_s"], pts["p_cam"], np.tile(Tn0, (n, 1, 1)),
        imu=ImuStream(i["t_s"], i["acc"], i["gyro"], i["quat_xyzw"]), T_imu_cam=st["T_imu_cam"],
        params=params,
    )  # fmt: skip


def plain_window(p: np.ndarray, a: np.ndarray, k: int) -> np.ndarray:
    """Σ α p / Σ α over the last k rows of a track (rows without a point count as rows)."""
    out = np.full_like(p, np.nan)
    for i in range(len(p)):
        sl = slice(max(0, i - k + 1), i + 1)
        ok = np.isfinite(p[sl]).all(axis=1)
        if ok.any():
            out[i] = (a[sl][ok, None] * p[sl][ok]).sum(axis=0) / a[sl][ok].sum()
    return out


def kalman(t: np.ndarray, z: np.ndarray) -> np.ndarray:
    """x = [p, v] (6), F = [[I, dt I], [0, I]], Q = q [[dt³/3 I, dt²/2 I], [dt²/2 I, dt I]],
    H = [I 0], R = r² I; started at the first measurement with v = 0, P = diag(r² I, v0² I);
    a measurement whose innovation y'S⁻¹y exceeds the χ²₃ 99.9 % gate is not used."""
    I3, Z3 = np.eye(3), np.zeros((3, 3))
    H = np.hstack([I3, Z3])
    out = np.full((len(t), 6), np.nan)
    x = P = None
    t_prev = 0.0
    for i in range(len(t)):
        has = np.isfinite(z[i]).all()
        if x is None:
            if has:
                x = np.concatenate([z[i], np.zeros(3)])
                P = np.block([[R**2 * I3, Z3], [Z3, V0**2 * I3]])
                t_prev = t[i]
                out[i] = x
            continue
        dt = t[i] - t_prev
        t_prev = t[i]
        F = np.block([[I3, dt * I3], [Z3, I3]])
        Qd = Q * np.block([[dt**3 / 3 * I3, dt**2 / 2 * I3], [dt**2 / 2 * I3, dt * I3]])
        x, P = F @ x, F @ P @ F.T + Qd
        if has:
            y = z[i] - H @ x
            S = H @ P @ H.T + R**2 * I3
            if y @ np.linalg.solve(S, y) <= GATE:
                G = P @ H.T @ np.linalg.inv(S)
                x, P = x + G @ y, (np.eye(6) - G @ H) @ P
        out[i] = x
    return out


@pytest.mark.parametrize("level,seed", [("slight", 3), ("moderate", 11), ("severe", 29)])
def test_published_window_into_the_kalman_filter_equals_the_transcription(
    level: str, seed: int
) -> None:
    df = _fused(level, seed, filter_input="window")
    assert df["track"].nunique() == 2
    for _, g in df[df["track"] >= 0].groupby("track"):
        g = g.sort_values("t_s", kind="stable")
        comp = g[["comp_x_m", "comp_y_m", "comp_z_m"]].to_numpy().copy()
        comp[(g["status"] != "ok").to_numpy()] = np.nan
        win = plain_window(comp, g["alpha"].to_numpy(), K)
        got_win = g[["win_x_m", "win_y_m", "win_z_m"]].to_numpy()
        assert np.allclose(got_win, win, atol=1e-9, rtol=0, equal_nan=True)
        assert set(g["kf_status"]) <= {"init", "update", "predict", "gated"}
        kf = kalman(g["t_s"].to_numpy(), win)
        got = g[["kf_x_m", "kf_y_m", "kf_z_m", "kf_vx_m_s", "kf_vy_m_s", "kf_vz_m_s"]].to_numpy()
        assert np.nanmax(np.abs(got - kf)) < 1e-9


def test_published_weights_are_the_plain_window_and_frames_stay_the_default() -> None:
    """The robust re-weighting and the lengthening never act on published weights; the
    default filter input is the frames (the window's output differs)."""
    a = _fused("severe", 5)
    b = _fused("severe", 5, filter_input="window")
    cols = ["win_x_m", "win_y_m", "win_z_m"]
    assert np.allclose(a[cols].to_numpy(), b[cols].to_numpy(), equal_nan=True)
    assert (a["window_len"] <= K).all()
    kf = ["kf_x_m", "kf_y_m", "kf_z_m"]
    assert not np.allclose(a[kf].to_numpy(), b[kf].to_numpy(), equal_nan=True)


def test_fuse_cli_filter_input(tmp_path: Path) -> None:
    d = tmp_path / "vib"
    code, _, err = run_cli("synth", "scene", "--out", str(d), "--vibration", "moderate", "--duration-s", "4",
                           "--points-only")  # fmt: skip
    assert code == 0, err
    base = ["fuse", "--points", str(d / "points.csv"), "--imu", str(d / "imu.csv"), "--T-imu-cam",
            str(d / "T_imu_cam.yaml"), "--weights", "published"]  # fmt: skip
    code, _, err = run_cli(*base, "--filter-input", "window", "-o", str(tmp_path / "w.csv"))
    assert code == 0, err
    code, _, err = run_cli(*base, "--filter-input", "windows", "-o", str(tmp_path / "x.csv"))
    assert code == 2 and "frames" in err and "window" in err
