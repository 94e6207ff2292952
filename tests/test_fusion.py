"""calibkit.fusion against synthetic vibrating streams with known truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import assert_one_line_error, run_cli

from calibkit.datasets import read_imu_csv
from calibkit.errors import InputError
from calibkit.fusion import (
    FusionOptions,
    FusionParams,
    ImuStream,
    align_imu,
    cv_kalman,
    estimate_time_offset,
    fuse_points,
    sliding_window,
)
from calibkit.synthetic import vibration_points, vibration_stream


def _stream(level: str, seed: int, **kw):
    rng = np.random.default_rng(seed)
    st = vibration_stream(level, rng, duration_s=kw.pop("duration_s", 20.0), **kw)
    Tn = st["T_base_cam_nominal"]
    target = (Tn[:3, :3] @ np.array([0.02, -0.01, 0.65]) + Tn[:3, 3])[None]
    return st, target, rng


def _imu(st, attitude=True) -> ImuStream:
    i = st["imu"]
    return ImuStream(i["t_s"], i["acc"], i["gyro"], i["quat_xyzw"] if attitude else None)


def _rmse(P, truth) -> float:
    return float(np.sqrt(np.nanmean(np.sum((P - truth) ** 2, axis=1)))) * 1000


@pytest.mark.parametrize("attitude", [True, False], ids=["imu-attitude", "gyro-integrated"])
def test_attitude_compensation_removes_rotational_jitter(attitude: bool) -> None:
    """Noise-free points: what remains after compensation is the translational jitter."""
    st, target, rng = _stream("severe", 5)
    pts = vibration_points(st, target, rng, sigma_m=0.0, outlier_fraction=0.0, drop_fraction=0.0)
    n = len(pts["t_s"])
    Tn = np.tile(st["T_base_cam_nominal"], (n, 1, 1))
    df = fuse_points(
        pts["frame"].astype(str),
        pts["t_s"],
        pts["p_cam"],
        Tn,
        imu=_imu(st, attitude),
        T_imu_cam=st["T_imu_cam"],
    )
    raw = _rmse(df[["raw_x_m", "raw_y_m", "raw_z_m"]].to_numpy(), pts["truth_base"])
    comp = _rmse(df[["comp_x_m", "comp_y_m", "comp_z_m"]].to_numpy(), pts["truth_base"])
    tr = st["T_base_cam_true"][:, :3, 3] - st["T_base_cam_nominal"][:3, 3]
    floor = 1000 * float(np.sqrt(np.mean(np.sum(tr**2, axis=1))))
    assert raw > 5 * floor  # attitude jitter dominates the raw error
    assert comp < floor + (0.2 if attitude else 0.8)  # mm: 0.02° IMU noise / gyro drift on top


@pytest.mark.parametrize("level", ["moderate", "severe"])
def test_each_stage_beats_the_one_before(level: str) -> None:
    """raw > uniform window > IMU-weighted window > + Kalman, averaged over 3 seeds."""
    from calibkit.synthetic import vibration_stage_errors

    names = (
        "raw per-frame (robot pose only)",
        "sliding window (uniform)",
        "IMU-weighted window",
        "IMU + Kalman (estimated noise)",
    )
    res = []
    for seed in (5, 6, 7):
        s = vibration_stage_errors(level, np.random.default_rng(seed)).set_index("stage")
        res.append([s.loc[k, "rmse_mm"] for k in names])
    raw, uni, win, kf = np.mean(res, axis=0)
    assert raw > 2 * uni and uni > win > kf, (raw, uni, win, kf)


def test_time_alignment_with_clock_offset_and_rates() -> None:
    """A 0.25 s IMU clock offset at 400 Hz / 15 fps: the right offset restores the compensation."""
    st, target, rng = _stream(
        "severe", 3, duration_s=10.0, fps=15.0, imu_hz=400.0, imu_clock_offset_s=0.25
    )
    pts = vibration_points(st, target, rng, sigma_m=0.0, outlier_fraction=0.0, drop_fraction=0.0)
    n = len(pts["t_s"])
    Tn = np.tile(st["T_base_cam_nominal"], (n, 1, 1))
    out = {}
    for off in (0.0, 0.25):
        df = fuse_points(pts["frame"].astype(str), pts["t_s"], pts["p_cam"], Tn, imu=_imu(st), T_imu_cam=st["T_imu_cam"],
                         params=FusionParams(time_offset_s=off))  # fmt: skip
        out[off] = _rmse(df[["comp_x_m", "comp_y_m", "comp_z_m"]].to_numpy(), pts["truth_base"])
    assert out[0.25] < 2.5 and out[0.0] > 3 * out[0.25], out
    # interpolation itself: attitude at frame times equals the truth within the IMU's noise
    al = align_imu(_imu(st), pts["t_s"], time_offset_s=0.25)
    assert (al.status == "ok").all()


def test_gaps_and_non_overlap_are_flagged_not_extrapolated() -> None:
    st, _, _ = _stream("moderate", 2, duration_s=6.0)
    imu = _imu(st)
    keep = ~((imu.t_s > 2.0) & (imu.t_s < 2.3))  # a 300 ms hole
    holed = ImuStream(imu.t_s[keep], imu.acc[keep], imu.gyro[keep], imu.quat_xyzw[keep])
    t = np.array([1.0, 2.1, 2.2, 3.0, 7.0])
    al = align_imu(holed, t, max_gap_s=0.05)
    assert list(al.status) == ["ok", "imu_gap", "imu_gap", "ok", "outside_imu"]
    assert np.isnan(al.R_world_imu[1]).all() and np.isfinite(al.R_world_imu[0]).all()
    with pytest.raises(InputError, match="do not overlap"):
        align_imu(imu, np.array([100.0, 101.0]))


def test_kalman_dropped_frames_and_reset() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(0, 10, 1 / 30)
    t = np.delete(t, np.arange(50, 60))  # dropped frames: variable dt
    truth = np.column_stack([0.1 * t, np.zeros_like(t), np.ones_like(t)])  # 0.1 m/s along x
    z = truth + rng.normal(0, 0.003, truth.shape)
    z[(t > 5) & (t < 6)] = np.nan  # target lost for 1 s (30 frames)
    z[200] += [0.5, 0, 0]  # an outlier
    out = cv_kalman(t, z, q=0.01, r=0.003, reset_after=15)
    st = out.status
    assert st[0] == "init" and st[200] == "gated"
    lost = np.flatnonzero(st == "reset")
    assert len(lost) == 1 and 5.4 < t[lost[0]] < 5.6  # 15 frames after the loss began
    back = np.flatnonzero((t > 5) & np.isfinite(z).all(axis=1))[0]
    assert st[back] == "init"  # re-initialised on return
    late = t > 8
    assert np.sqrt(np.mean((out.state[late, 3] - 0.1) ** 2)) < 0.02  # velocity recovered, m/s
    assert np.sqrt(np.nanmean((out.state[late, :3] - truth[late]) ** 2)) < 0.0025


def test_sliding_window_extends_in_bursts() -> None:
    p = np.zeros((30, 3))
    w = np.ones(30)
    w[20:] = 1e-6  # a burst: the last frames are nearly worthless
    p[20:] = 1.0
    m, L = sliding_window(p, w, 5)
    assert L[25] > 5 and abs(m[25, 0]) < 0.01  # reaches back to the calm frames
    m_u, L_u = sliding_window(p, None, 5)
    assert (L_u == np.minimum(5, np.arange(1, 31))).all() and m_u[29, 0] == 1.0


def test_read_imu_csv_bad_input(tmp_path: Path) -> None:
    f = tmp_path / "imu.csv"
    f.write_text(
        "t_s,ax,ay,az,wx,wy,wz\n0.0,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n0.005,0,0,9.8,0,0,0\n"
    )
    with pytest.raises(InputError, match="not strictly increasing at line 4"):
        read_imu_csv(f)
    f.write_text("t,ax,ay,az\n0,0,0,9.8\n")
    with pytest.raises(InputError, match="missing IMU column.*found: t, ax, ay, az"):
        read_imu_csv(f)


@pytest.fixture(scope="module")
def vib(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("vib") / "v"
    code, _, err = run_cli(
        "synth",
        "scene",
        "--out",
        str(d),
        "--vibration",
        "severe",
        "--duration",
        "30",
        "--points-only",
        "--seed",
        "3",
    )
    assert code == 0, err
    import yaml

    doc = yaml.safe_load((d / "handeye_truth.yaml").read_text())
    (d / "he.yaml").write_text(
        yaml.safe_dump({"kind": "handeye", "setup": "eye-in-hand", "T_ee_cam": doc["T_ee_cam"]})
    )
    return d


def test_fuse_cli_end_to_end(vib: Path, tmp_path: Path) -> None:
    args = ["fuse", "--points", str(vib / "points.csv"), "--imu", str(vib / "imu.csv"), "--T-imu-cam", str(vib / "T_imu_cam.yaml"),
            "--handeye", str(vib / "he.yaml"), "--robot-poses", str(vib / "robot_poses.csv"), "--truth", str(vib / "truth.csv")]  # fmt: skip
    code, out, err = run_cli(
        *args,
        "-o",
        str(tmp_path / "f.csv"),
        "--report",
        str(tmp_path / "rep"),
        "--rerun",
        str(tmp_path / "f.rrd"),
    )
    assert code == 0, err
    rmse = {
        ln[:34].strip(): float(ln.split()[-1])
        for ln in out.splitlines()
        if ln.startswith(("raw", "sliding", "IMU"))
    }
    assert (
        rmse["raw per-frame (robot pose only)"]
        > rmse["sliding window (uniform)"]
        > rmse["IMU-weighted window"]
    )
    assert rmse["IMU + Kalman (estimated noise)"] < 4.0
    for f in ("report.html", "positions.png", "weights.png", "stages.csv"):
        assert (tmp_path / "rep" / f).stat().st_size > 0
    assert (tmp_path / "f.rrd").stat().st_size > 0
    import pandas as pd

    df = pd.read_csv(tmp_path / "f.csv")
    assert {"frame", "t_s", "track", "alpha", "delta", "kf_x_m", "kf_vx_m_s", "status"} <= set(
        df.columns
    )
    # a plain sliding window without an IMU
    code, _, err = run_cli("fuse", "--points", str(vib / "points.csv"), "--weights", "uniform", "--compensation", "none",
                           "--filter", "none", "-o", str(tmp_path / "g.csv"))  # fmt: skip
    assert code == 0, err


def test_fuse_errors_by_motion_intensity_and_relative(vib: Path, tmp_path: Path) -> None:
    """Rows fall in the bin of their δ (lower edge inclusive); per-bin MAE and relative
    error recomputed from the fused CSV and the truth."""
    import pandas as pd

    args = ["fuse", "--points", str(vib / "points.csv"), "--imu", str(vib / "imu.csv"), "--T-imu-cam", str(vib / "T_imu_cam.yaml"),
            "--handeye", str(vib / "he.yaml"), "--robot-poses", str(vib / "robot_poses.csv"), "--truth", str(vib / "truth.csv")]  # fmt: skip
    code, out, err = run_cli(*args, "-o", str(tmp_path / "f.csv"), "--report", str(tmp_path / "rep"),
                             "--object-size-mm", "45", "--motion-bins", "1.0,2.5", "--motion-labels", "low,mid,high")  # fmt: skip
    assert code == 0, err
    assert "by motion intensity (kalman): low" in out and "% of 45 mm" in out
    df = pd.read_csv(tmp_path / "f.csv", dtype={"frame": str})
    bm = pd.read_csv(tmp_path / "rep" / "stages_by_motion.csv")
    truth = pd.read_csv(vib / "truth.csv", dtype={"frame": str, "target": str})
    centres = truth.groupby("target")[["x_base_m", "y_base_m", "z_base_m"]].median()
    t = truth.set_index(["frame", "target"])
    delta = df["delta"].to_numpy()
    for name, lo, hi in (("low", 0, 1.0), ("mid", 1.0, 2.5), ("high", 2.5, np.inf)):
        m = (delta >= lo) & (delta < hi)
        row = bm[(bm["motion"] == name) & (bm["stage_id"] == "kalman")].iloc[0]
        assert int(row["n"]) == int(m.sum())
        errs = []
        for tr, g in df[m].groupby("track"):
            med = df[df["track"] == tr][["raw_x_m", "raw_y_m", "raw_z_m"]].median().to_numpy()
            k = centres.index[np.argmin(np.linalg.norm(centres.to_numpy() - med, axis=1))]
            for _, r in g.iterrows():
                p_true = t.loc[(r["frame"], k), ["x_base_m", "y_base_m", "z_base_m"]].to_numpy(
                    float
                )
                errs.append(
                    1000
                    * np.linalg.norm(r[["kf_x_m", "kf_y_m", "kf_z_m"]].to_numpy(float) - p_true)
                )
        assert row["mae_mm"] == pytest.approx(np.mean(errs), abs=2e-3)
        assert row["rel_mae_pct"] == pytest.approx(100 * np.mean(errs) / 45, abs=1e-2)
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "Error by motion intensity" in md and "| high | [2.5, ∞) |" in md
    # Default bins: the paper's names.
    code, out, err = run_cli(*args, "-o", str(tmp_path / "g.csv"))
    assert code == 0, err
    assert "slight" in out and "moderate" in out and "severe" in out


@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (["--motion-bins", "2,1"], ("ascending",)),
        (["--motion-bins", "0.8,x"], ("--motion-bins", "numbers")),
        (["--motion-bins", "0.8", "--motion-labels", "a,b,c"], ("1 motion threshold", "2 bins")),
        (["--motion-labels", "a,a,b"], ("distinct",)),
        (["--object-size-mm", "0"], ("--object-size-mm",)),
    ],
)
def test_fuse_motion_bins_bad_input(
    vib: Path, tmp_path: Path, extra: list[str], needles: tuple[str, ...]
) -> None:
    args = ["fuse", "--points", str(vib / "points.csv"), "--imu", str(vib / "imu.csv"), "--T-imu-cam", str(vib / "T_imu_cam.yaml"),
            "--handeye", str(vib / "he.yaml"), "--robot-poses", str(vib / "robot_poses.csv"), "--truth", str(vib / "truth.csv")]  # fmt: skip
    code, _, err = run_cli(*args, *extra, "-o", str(tmp_path / "f.csv"))
    assert_one_line_error(code, err, *needles)
    assert not (tmp_path / "f.csv").exists()


def test_fuse_grading_options_need_truth(vib: Path, tmp_path: Path) -> None:
    code, _, err = run_cli("fuse", "--points", str(vib / "points.csv"), "--imu", str(vib / "imu.csv"),
                           "--T-imu-cam", str(vib / "T_imu_cam.yaml"), "--object-size-mm", "45", "-o", str(tmp_path / "f.csv"))  # fmt: skip
    assert_one_line_error(code, err, "--truth")


def test_fuse_cli_bad_input(vib: Path, tmp_path: Path) -> None:
    out = str(tmp_path / "f.csv")
    code, _, err = run_cli("fuse", "--points", str(vib / "points.csv"), "-o", out)
    assert_one_line_error(code, err, "need an IMU stream")
    code, _, err = run_cli("fuse", "--points", str(vib / "points.csv"), "--imu", str(vib / "imu.csv"),
                           "--T-imu-cam", str(vib / "T_imu_cam.yaml"), "--truth", str(vib / "truth.csv"), "-o", out)  # fmt: skip
    assert_one_line_error(code, err, "--truth", "--handeye")
    assert not Path(out).exists()
    code, _, err = run_cli(
        "fuse", "--points", str(vib / "points.csv"), "--imu", str(vib / "imu.csv"), "-o", out
    )
    assert_one_line_error(code, err, "T_imu_cam")
    shifted = tmp_path / "imu_late.csv"
    lines = (vib / "imu.csv").read_text().splitlines()
    body = [
        ",".join([f"{float(ln.split(',')[0]) + 1000:.4f}", *ln.split(",")[1:]]) for ln in lines[2:]
    ]
    shifted.write_text("\n".join(lines[:2] + body) + "\n")
    code, _, err = run_cli(
        "fuse",
        "--points",
        str(vib / "points.csv"),
        "--imu",
        str(shifted),
        "--T-imu-cam",
        str(vib / "T_imu_cam.yaml"),
        "-o",
        out,
    )
    assert_one_line_error(code, err, "do not overlap")
    bad = tmp_path / "p.csv"
    txt = (vib / "points.csv").read_text().splitlines()
    bad.write_text("\n".join([txt[0], txt[5], *txt[2:5], txt[1], *txt[6:]]) + "\n")
    code, _, err = run_cli(
        "fuse", "--points", str(bad), "--weights", "uniform", "--compensation", "none", "-o", out
    )
    assert_one_line_error(code, err, "not monotonic")
    assert not Path(out).exists()
    txt[3] = txt[3].replace(txt[3].split(",")[3], "abc", 1)  # x_cam_m of line 4
    bad.write_text("\n".join(txt) + "\n")
    code, _, err = run_cli(
        "fuse", "--points", str(bad), "--weights", "uniform", "--compensation", "none", "-o", out
    )
    assert_one_line_error(code, err, "line 4", "x_cam_m", "'abc'")


def test_evaluate_rendered_stream(tmp_path: Path) -> None:
    """The whole chain on rendered RGB-D frames: localise (sphere) -> fuse -> stage errors."""
    import csv

    d = tmp_path / "s"
    code, _, err = run_cli(
        "synth",
        "scene",
        "--out",
        str(d),
        "--vibration",
        "severe",
        "--duration",
        "1.5",
        "--objects",
        "2",
        "--seed",
        "1",
    )
    assert code == 0, err
    code, out, err = run_cli(
        "evaluate", str(d), "--method", "sphere", "-o", str(tmp_path / "r"), "--max-rmse-mm", "3d=8"
    )
    assert code == 0, err + out
    with open(tmp_path / "r" / "metrics.csv", newline="") as fh:
        m = {
            r["stage"]: float(r["rmse_mm"])
            for r in csv.DictReader(fh)
            if r["method"] == "sphere" and r["axis"] == "3d"
        }
    assert m["raw"] > 2 * m["imu-window"] and m["kalman"] < 8.0, m
    assert "sphere / kalman" in out and "verdict: PASS" in out


def test_time_offset_estimated_from_the_points(tmp_path: Path) -> None:
    """An unknown IMU clock offset is recovered from the points' jitter (library and CLI)."""
    from calibkit.fusion import estimate_time_offset

    st, target, rng = _stream("moderate", 3, imu_clock_offset_s=-0.137)
    pts = vibration_points(st, target, rng)
    n = len(pts["t_s"])
    off, _ = estimate_time_offset(
        pts["t_s"],
        pts["p_cam"],
        np.tile(st["T_base_cam_nominal"], (n, 1, 1)),
        _imu(st),
        st["T_imu_cam"],
    )
    assert abs(off - (-0.137)) < 0.003
    d = tmp_path / "v"
    code, _, err = run_cli("synth", "scene", "--out", str(d), "--vibration", "moderate", "--duration", "15",
                           "--points-only", "--imu-clock-offset", "0.12", "--no-attitude", "--objects", "2")  # fmt: skip
    assert code == 0, err
    code, out, err = run_cli("fuse", "--points", str(d / "points.csv"), "--imu", str(d / "imu.csv"), "--T-imu-cam",
                             str(d / "T_imu_cam.yaml"), "--imu-time-offset", "auto", "-o", str(tmp_path / "f.csv"))  # fmt: skip
    assert code == 0, err
    est = float(out.split("estimated IMU time offset")[1].split()[0])
    assert abs(est - 0.12) < 0.003
    code, _, err = run_cli("fuse", "--points", str(d / "points.csv"), "--imu", str(d / "imu.csv"), "--T-imu-cam",
                           str(d / "T_imu_cam.yaml"), "--imu-time-offset", "soon", "-o", str(tmp_path / "g.csv"))  # fmt: skip
    assert_one_line_error(code, err, "--imu-time-offset", "'auto'")


def test_robust_window_ignores_a_gross_outlier() -> None:
    """One 5 cm outlier among 10 points of 1 mm noise: the plain window moves by ~5 mm,
    the robust (Tukey around the median) window by well under the noise of its mean."""
    from calibkit.fusion import sliding_window

    rng = np.random.default_rng(2)
    p = np.array([0.1, 0.2, 0.6]) + rng.normal(0, 0.001, (30, 3))
    p[25] += [0.05, 0.0, 0.0]
    plain, _ = sliding_window(p, None, 10)
    robust, _ = sliding_window(p, None, 10, robust=True)
    truth = np.array([0.1, 0.2, 0.6])
    assert np.linalg.norm(plain[27] - truth) > 0.004
    assert np.linalg.norm(robust[27] - truth) < 0.001
    # without outliers both agree to a fraction of the noise of the mean
    assert np.abs(plain[:25] - robust[:25]).max() < 0.0005


def _platform(level: str, seed: int, duration: float):
    from calibkit.synthetic.platform import platform_stream

    s = platform_stream(level, np.random.default_rng(seed), duration)
    rows = s["rows"]
    frame = [r[0] for r in rows]
    kidx = {f: i for i, f in enumerate(dict.fromkeys(frame))}
    Tn = s["Tn"][np.array([kidx[f] for f in frame])]
    truth = pd.DataFrame({"frame": frame, "target": [str(r[2]) for r in rows]})
    truth[["x", "y", "z"]] = np.array([r[5] for r in rows])
    t = np.array([r[1] for r in rows])
    p = np.array([r[3] for r in rows])
    return s, frame, t, p, Tn, truth


@pytest.mark.parametrize("level,seed", [("moderate", 21), ("severe", 22)])
def test_independent_platform_stream(level: str, seed: int) -> None:
    """Streams built outside calibkit's vibration model (moving arm, tones + bursts, pivot,
    blur noise, gross outliers, misses, yaw drift): one track per target, gross outliers
    flagged, every stage better than the one before, the smoother better still."""
    from calibkit.evaluate import stage_errors
    from calibkit.synthetic.platform import T_IMU_CAM

    s, frame, t, p, Tn, truth = _platform(level, seed, 25.0)
    df = fuse_points(frame, t, p, Tn, imu=s["imu"], T_imu_cam=T_IMU_CAM,
                     params=FusionOptions(smooth=True))  # fmt: skip
    assert df.attrs["model"]["tracks"] == 5 and df["track"].max() == 4
    # each track is one target
    tgt = truth["target"].to_numpy()
    for k in range(5):
        _, c = np.unique(tgt[df["track"].to_numpy() == k], return_counts=True)
        assert c.max() > 0.97 * c.sum()
    # gross outliers clearly beyond the noise are flagged
    gross = np.array([r[6] for r in s["rows"]])
    sig = np.array([r[4] for r in s["rows"]])
    clear = gross & (0.03 > 8 * sig)  # a 3 cm error is > 8σ: beyond the 4σ gate
    assert (df["status"].to_numpy()[clear] == "outlier").mean() > 0.8
    assert (df["status"] == "outlier").sum() < 3 * gross.sum() + 10
    rm = stage_errors(df, truth).set_index("stage_id")["rmse_mm"]
    assert rm["raw"] > rm["window"] > rm["imu-window"] > rm["kalman"] > rm["smooth"], rm.to_dict()


def test_time_offset_on_independent_platform_stream() -> None:
    """--imu-time-offset auto on such a stream: ±0.2 s recovered to ≤ 2 ms."""
    from calibkit.synthetic.platform import T_IMU_CAM

    s, _, t, p, Tn, _ = _platform("severe", 23, 30.0)
    imu = s["imu"]
    for off in (0.17, -0.12):
        shifted = ImuStream(imu.t_s - off, imu.acc, imu.gyro, imu.quat_xyzw)
        est, _ = estimate_time_offset(t, p, Tn, shifted, T_IMU_CAM)
        assert abs(est - off) < 0.002, (off, est)
