"""The lines the CLI prints for each result (stdout), from typed results."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from calibkit.detect import DetectionResult
from calibkit.results import (
    DroppedStation,
    ErrorReport,
    FusionResult,
    HandEyeCheck,
    HandEyeResult,
    IntrinsicsResult,
    LocalizationResult,
)

if TYPE_CHECKING:
    from calibkit.workflows import KinematicRun

#: Where an output went (printed as given).
Where = str | os.PathLike[str]

__all__ = [
    "error_report_lines",
    "fusion_lines",
    "handeye_check_lines",
    "handeye_lines",
    "intrinsics_lines",
    "localize_lines",
]


#: Excluded stations listed one per line in a summary; the rest are counted.
MAX_LISTED = 12


def intrinsics_lines(
    res: IntrinsicsResult, det: DetectionResult, *, out: Where, report_dir: Where | None = None
) -> list[str]:
    """Summary of a calibration: the camera with 1σ, fit quality, what was not used."""
    cam, s = res.camera, res.std
    lines = [
        f"camera {cam.width}x{cam.height}, model {cam.model}: {len(res.per_view)} views, {res.n_points} corners",
        f"  fx = {cam.fx:.3f} ± {s['fx']:.3f} px   fy = {cam.fy:.3f} ± {s['fy']:.3f} px",
        f"  cx = {cam.cx:.3f} ± {s['cx']:.3f} px   cy = {cam.cy:.3f} ± {s['cy']:.3f} px   (1σ)",
        "  distortion: "
        + ", ".join(
            f"{n}={v:.5g}±{s[n]:.2g}" for n, v in zip(res.param_names[4:], cam.dist, strict=True)
        ),
        f"  reprojection RMS {res.rms_px:.4f} px; corner noise {res.sigma_px:.4f} px",
    ]
    cv = res.cross_validation
    if cv is not None:
        lines.append(
            f"  cross-validation: fx spread {cv.fx_std_px:.3f} px over {cv.folds} folds, held-out RMS {cv.heldout_rms_px:.4f} px"
        )
    if res.sigma_scale > 1.0:
        v = res.std_validated
        lines.append(
            f"  validated 1σ (formal × {res.sigma_scale:.2f}, from the cross-validation spread: the "
            f"views disagree beyond their noise): fx ± {v['fx']:.3f}, fy ± {v['fy']:.3f}, "
            f"cx ± {v['cx']:.3f}, cy ± {v['cy']:.3f} px"
        )
    lines += [f"  image {f.name}: not used: {f.reason}" for f in det.failures]
    lines += [f"  view {v.name}: rejected: {v.reason}" for v in res.rejected_views]
    lines += [f"  view {v.name}: kept although flagged: {v.reason}" for v in res.flagged_views_kept]
    if res.rejected_corners:
        lines.append(f"  {len(res.rejected_corners)} outlier corners rejected")
    lines += [f"  WARNING: {w}" for w in res.warnings]
    lines.append(f"wrote {out}" + (f" and report {report_dir}/report.html" if report_dir else ""))
    return lines


def handeye_lines(
    res: HandEyeResult, dropped: Sequence[DroppedStation], *, out: Where
) -> list[str]:
    """Summary of a hand-eye result: the camera transform with 1σ, residuals,
    verification, excluded and dropped stations, warnings."""
    X = res.camera_pose
    how = " jackknife" if res.std_source == "jackknife" else ""
    std_t = (
        f"  (1σ{how} {', '.join(f'{v:.2f}' for v in res.std_translation_mm)} mm)"
        if res.std_translation_mm
        else ""
    )
    std_r = (
        f"  (1σ{how} {', '.join(f'{v:.3f}' for v in res.std_rotation_deg)} deg)"
        if res.std_rotation_deg
        else ""
    )
    lines = [
        f"{res.setup}: {len(res.station_ids)} stations, method {res.method}",
        f"  {X.name} translation: {', '.join(f'{v * 1000:.2f}' for v in X.translation_m)} mm{std_t}",
        f"  {X.name} quaternion_xyzw: {', '.join(f'{v:.6f}' for v in X.quat_xyzw)}{std_r}",
        f"  residual RMS: {res.rms_translation_mm:.2f} mm, {res.rms_rotation_deg:.3f} deg",
    ]
    vt, vr = res.std_validated_translation_mm, res.std_validated_rotation_deg
    if vt and vr and (vt != res.std_translation_mm or vr != res.std_rotation_deg):
        lines.append(
            f"  validated 1σ (the leave-one-out spread exceeds the covariance's): translation "
            f"{', '.join(f'{v:.2f}' for v in vt)} mm, rotation {', '.join(f'{v:.3f}' for v in vr)} deg"
        )
    elif res.std_source == "none":
        lines.append("  no 1σ: the method has no covariance and too few stations for a jackknife")
    v = res.verification
    if v is not None:
        lines.append(
            f"  leave-one-out board pose error: median {v.position_mm.median:.2f} mm / {v.rotation_deg.median:.3f} deg, "
            f"max {v.position_mm.max:.2f} mm / {v.rotation_deg.max:.3f} deg"
        )
    lines += [
        f"  station {e.id}: excluded: {e.reason} (angle mismatch {e.median_angle_mismatch_deg:.2f} deg, pitch {e.median_pitch_mismatch_mm:.1f} mm)"
        for e in res.excluded[:MAX_LISTED]
    ]
    if len(res.excluded) > MAX_LISTED:  # a stream gives thousands of stations
        lines.append(
            f"  … and {len(res.excluded) - MAX_LISTED} more excluded stations (all are in the result file)"
        )
    lines += [f"  station {d.id}: dropped: {d.reason}" for d in dropped]
    lines += [f"  WARNING: {w}" for w in res.warnings]
    lines.append(f"wrote {out}")
    return lines


def handeye_check_lines(
    check: HandEyeCheck, dropped: Sequence[DroppedStation], *, out: Where | None
) -> list[str]:
    """Summary of a hand-eye check on new stations: per station, then RMS / mean / max."""
    ref = {"result": "the result's fixed board pose", "others": "the other new stations"}[
        check.reference
    ]
    lines = [
        f"{check.setup} result on {len(check.stations)} new stations, board at its {check.point} against {ref}:"
    ]
    lines.append(f"  {'station':<10} {'dx':>8} {'dy':>8} {'dz':>8} {'|d| mm':>8} {'deg':>7}")
    for e in check.stations:
        lines.append(
            f"  {e.id:<10} "
            + " ".join(f"{v:8.2f}" for v in e.translation_mm)
            + f" {e.position_mm:8.2f} {e.rotation_deg:7.3f}"
        )
    p, r = check.position_mm, check.rotation_deg
    lines.append(
        f"  position: RMS {check.rms_mm:.2f} mm, mean {p.mean:.2f}, median {p.median:.2f}, max {p.max:.2f} mm"
    )
    lines.append(
        f"  rotation: RMS {check.rms_deg:.3f} deg, mean {r.mean:.3f}, median {r.median:.3f}, max {r.max:.3f} deg"
    )
    lines += [f"  station {d.id}: dropped: {d.reason}" for d in dropped]
    if check.passed is not None:
        lim = ", ".join(f"{k.replace('_', ' ')} ≤ {v:g}" for k, v in check.limits.items())
        lines.append(f"verdict: {'PASS' if check.passed else 'FAIL'} ({lim})")
    if out is not None:
        lines.append(f"wrote {out}")
    return lines


def error_report_lines(
    report: ErrorReport, by: Sequence[str], out_dir: Where, *, cross: bool = False
) -> list[str]:
    """RMSE per axis and MAE 3D (mm) per group of ``by[0]`` (``cross``: per combination of
    all of ``by``), the failed checks and the verdict, and where the report is."""
    from calibkit.metrics import grouped_rows

    keys = list(by) if cross else list(by[:1])
    t = grouped_rows(report.metrics, keys, by)
    lines = [
        f"{'group':<30} {'n':>6} "
        + " ".join(f"{'RMSE ' + a:>9}" for a in ("x", "y", "z", "3D"))
        + f" {'MAE 3D':>9}  (mm)"
    ]
    for key, g in t.groupby(keys, sort=False, observed=True) if keys else [("all", t)]:
        r = {row["axis"]: row for _, row in g.iterrows()}
        name = " / ".join(map(str, key)) if isinstance(key, tuple) else str(key)
        lines.append(
            f"{name:<30} {int(r['x']['n']):>6} "
            + " ".join(f"{r[a]['rmse_mm']:>9.3f}" for a in ("x", "y", "z", "3d"))
            + f" {r['3d']['mae_mm']:>9.3f}"
        )
    if report.checks:
        bad = report.failed
        for c in bad[:10]:
            lines.append(f"FAIL {c.group} {c.axis} {c.statistic} {c.value:.3f} mm > {c.limit:g} mm")
        if bad:
            lines.append(f"verdict: FAIL ({len(bad)} of {len(report.checks)} checks)")
        else:
            lines.append(f"verdict: PASS ({len(report.checks)} checks)")
    lines.append(f"report: {Path(out_dir) / 'report.html'}")
    return lines


def localize_lines(result: LocalizationResult, *, out: Where) -> list[str]:
    """Summary of a :class:`calibkit.results.LocalizationResult`."""
    n, ok = len(result.rows), result.n_located
    return [
        f"{n} boxes in {len(result.frames)} frames: {ok} located, {n - ok} rejected; wrote {out}"
    ]


def model_line(model: dict) -> str:
    """One line of what a fused stream learned about itself (FusionResult.model)."""
    c = model["noise"]
    s = (
        f"stream model: {model['tracks']} track(s), {model['outliers']} outlier(s); noise σ = "
        f"{1000 * c['c0_m']:.2f} mm + {1000 * c['cz_m_per_m2']:.2f} mm·z²[m] + "
        f"{1000 * c['comega_m_per_rad_s']:.2f} mm·‖ω‖[rad/s] + {1000 * c['cacc_m_per_m_s2']:.2f} mm·‖a‖[m/s²]"
    )
    if model["lever_arm_applied"]:
        s += (
            "; lever arm "
            + " ".join(f"{1000 * v:+.1f}" for v in model["lever_arm_m"])
            + " mm (camera frame)"
        )
    else:
        s += "; lever arm not significant"
    q = list(model["q_m2_s3"].values())
    if q:
        s += (
            f"; Kalman q {min(q):.1e}–{max(q):.1e} m²/s³"
            if len(q) > 1
            else f"; Kalman q {q[0]:.1e} m²/s³"
        )
    return s


def fusion_lines(result: FusionResult, *, out: Where, report_dir: Where | None = None) -> list[str]:
    """Summary of a :class:`calibkit.results.FusionResult`: the estimated IMU offset, row
    and track counts, the errors per stage (with the truth) and where the report is."""
    lines = []
    if result.time_offset_estimated:
        lines.append(
            f"estimated IMU time offset {result.time_offset_s:+.4f} s (residual scatter {1000 * (result.time_offset_scatter_m or 0.0):.2f} mm)"
        )
    counts = ", ".join(f"{k} {v}" for k, v in result.status_counts.items())
    lines.append(
        f"{len(result.rows)} rows, {result.n_tracks} track(s); {counts}; wrote {out} ({result.frame} frame)"
    )
    if result.model:
        lines.append(model_line(result.model))
    if result.stages is not None:
        lines.append(f"{'stage':<34} {'n':>6} {'MAE':>8} {'STD':>8} {'RMSE':>8}  (3D error, mm)")
        prev = None
        for _, r in result.stages.iterrows():
            worse = prev is not None and r["rmse_mm"] >= prev and r["stage_id"] != "imu"
            if r["stage_id"] != "imu":
                prev = r["rmse_mm"]
            lines.append(
                f"{r['stage']:<34} {int(r['n']):>6} {r['mae_mm']:>8.2f} {r['std_mm']:>8.2f} {r['rmse_mm']:>8.2f}"
                + ("  (no better than the stage before)" if worse else "")
                + (
                    f"  ({r['rel_mae_pct']:.2f} % of {result.object_size_mm:g} mm)"
                    if result.object_size_mm
                    else ""
                )
            )
        bm = result.stages_by_motion
        if bm is not None and len(bm):
            last = result.stages["stage_id"].iloc[-1]
            fin = bm[bm["stage_id"] == last]
            lines.append(
                f"by motion intensity ({last}): "
                + "; ".join(
                    f"{r['motion']} {int(r['n'])} rows"
                    + (f" MAE {r['mae_mm']:.2f} mm" if int(r["n"]) else "")
                    for _, r in fin.iterrows()
                )
            )
    if report_dir is not None:
        lines.append(f"report: {Path(report_dir) / 'report.html'}")
    return lines


def kinematic_lines(run: KinematicRun, *, out: Where, urdf: Where | None = None) -> list[str]:
    """Summary of a kinematic calibration: identified errors with 1σ, what was fixed and
    why, residuals and held-out accuracy before / after."""
    import numpy as np

    res = run.result
    tracker = res.setup == "tracker"
    with_what = "the tool point and the tracker pose" if tracker else "X and Z"
    lines = [
        f"{run.robot.name}, {res.setup}: {len(run.ids)} stations; {len(res.deltas)} row errors identified "
        f"with {with_what}, {len(res.fixed)} fixed",
        f"  condition number {res.condition:.0f} of the column-scaled Jacobian: "
        + (
            "well conditioned (below 100)"
            if res.condition < 100
            else "the identified errors partly trade off against each other (above 100): "
            "stations over more of each joint's range lower it"
        ),
    ]
    if tracker:
        lines.append(
            "  tool point on the flange: "
            + ", ".join(f"{1000 * v:.3f}" for v in res.X[:3, 3])
            + " mm; tracker 1σ "
            + f"{res.noise['sigma_position_mm']:.3f} mm"
        )
    for k, v in res.deltas.items():
        ang = k.endswith(("dtheta", "dalpha"))
        f, u = (float(np.degrees(1.0)), "deg") if ang else (1000.0, "mm")
        lines.append(f"  {k:24s} {v * f:+9.4f} ± {res.sigma[k] * f:.4f} {u}")
    for k, why in res.fixed.items():
        lines.append(f"  {k:24s} fixed: {why}")
    sig = [k for k, v in res.deltas.items() if abs(v) > 3 * res.sigma[k]]
    lines.append(
        f"  {len(sig)} of {len(res.deltas)} identified errors beyond 3σ"
        + (
            ""
            if sig
            else ": the nominal table fits these stations (no significant kinematic error)"
        )
    )

    def rms(v: tuple[float, float]) -> str:
        return f"{v[0]:.2f} mm" + ("" if tracker else f" / {v[1]:.3f} deg")

    lines.append(
        f"  station residual RMS: nominal table {rms(res.rms_nominal)} -> calibrated {rms(res.rms_calibrated)}"
    )
    what = "point" if tracker else "board position"
    ref = "tool point and tracker pose only" if tracker else "hand-eye only"
    for label, held in (
        ("every k-th station", run.heldout_mm),
        ("whole regions of joint space", run.heldout_cluster_mm),
    ):
        if held is not None and np.isfinite(held[0]):
            lines.append(
                f"  held-out {what} RMS ({label}): nominal table ({ref}) {held[0]:.2f} mm -> "
                f"calibrated {held[1]:.2f} mm"
            )
    if run.test_session_mm is not None:
        nom, cal, n = run.test_session_mm
        lines.append(
            f"  second session ({n} stations): {what} RMS nominal table {nom:.2f} mm -> "
            f"calibrated {cal:.2f} mm ({100 * (1 - cal / nom):.0f} % of the error removed)"
        )
    lines += [f"  WARNING: {w}" for w in res.warnings]
    lines.append(f"wrote {out}" + (f" and {urdf}" if urdf else ""))
    return lines
