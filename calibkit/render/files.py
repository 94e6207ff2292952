"""Result files: the camera file of a calibration, the hand-eye result YAML, the
localisation output and the fused stream (CSV)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from calibkit.detect import DetectionResult
from calibkit.results import (
    DroppedStation,
    FusionResult,
    HandEyeCheck,
    HandEyeResult,
    IntrinsicsResult,
    LocalizationResult,
    Provenance,
    handeye_frame_names,
)

if TYPE_CHECKING:
    from calibkit.workflows import KinematicRun
from calibkit.targets import TargetSpec

__all__ = [
    "camera_file_extra",
    "handeye_file_document",
    "points_csv",
    "write_camera_result",
    "write_fused_csv",
    "write_handeye_result",
    "write_points_csv",
]


def camera_file_extra(
    result: IntrinsicsResult,
    *,
    detection: DetectionResult | None = None,
    target: TargetSpec | None = None,
    provenance: Provenance | None = None,
) -> dict[str, object]:
    """The calibkit keys after the ROS camera_info keys of a calibrated camera file:
    fit quality, 1σ, rejections, coverage, checks, the detection failures, the target
    and how the file was made."""
    extra = dict(result.file_fields())
    if detection is not None:
        extra["detection_failures"] = [
            {"image": f.name, "reason": f.reason} for f in detection.failures
        ]
    if target is not None:
        extra["target"] = target.to_dict()
    extra.update(provenance or {})
    return extra


def write_camera_result(
    path: str | os.PathLike[str],
    result: IntrinsicsResult,
    *,
    detection: DetectionResult | None = None,
    target: TargetSpec | None = None,
    provenance: Provenance | None = None,
) -> None:
    """Write a calibrated camera (any camera format; calibkit keys where it has room)."""
    from calibkit.camera import save_camera

    save_camera(
        path,
        result.camera,
        extra=camera_file_extra(result, detection=detection, target=target, provenance=provenance),
    )


def handeye_file_document(
    result: HandEyeResult,
    *,
    dropped: Sequence[DroppedStation] = (),
    provenance: Provenance | None = None,
    extra: Mapping[str, object] | None = None,
) -> dict[str, object]:
    """The hand-eye result file (``kind: handeye``, :meth:`HandEyeResult.to_dict`) with
    the dropped stations, ``extra`` sections (a stream's clock) and how it was made."""
    doc = result.to_dict()
    doc.update(extra or {})
    if dropped or provenance is not None:
        doc["dropped_stations"] = [d.to_dict() for d in dropped]
    doc.update(provenance or {})
    return doc


def write_handeye_result(
    path: str | os.PathLike[str],
    result: HandEyeResult,
    *,
    dropped: Sequence[DroppedStation] = (),
    provenance: Provenance | None = None,
    extra: Mapping[str, object] | None = None,
) -> None:
    """Write the hand-eye result YAML atomically."""
    from calibkit.io import write_yaml

    doc = handeye_file_document(result, dropped=dropped, provenance=provenance, extra=extra)
    write_yaml(path, doc)


def points_csv(result: LocalizationResult) -> str:
    """The localisation output: one row per box, ``frame, box, class, confidence``, the
    box's size and centre (px; the pixel of the chain pixel → camera → base), the point in the camera frame (and the base / tool frame, m; empty
    where rejected), ``valid_ratio``, the truth the estimator targets (``estimates``),
    ``status``, ``reason``."""
    from calibkit.io import csv_text

    def cells(p: np.ndarray) -> list[str]:
        return [f"{v:.6f}" if np.isfinite(v) else "" for v in p]

    header = [
        "frame",
        "box",
        "class",
        "confidence",
        "box_w_px",
        "box_h_px",
        "box_u_px",
        "box_v_px",
        "x_cam_m",
        "y_cam_m",
        "z_cam_m",
    ]
    if result.frame == "base":
        header += ["x_base_m", "y_base_m", "z_base_m"]
    if result.with_tool:
        header += ["x_tool_m", "y_tool_m", "z_tool_m"]
    header += ["valid_ratio", "estimates", "status", "reason"]
    rows = []
    for r in result.rows:
        b = r.box_px
        size = (
            ["", "", "", ""]
            if b is None
            else [
                f"{b[2] - b[0]:.1f}",
                f"{b[3] - b[1]:.1f}",
                f"{(b[0] + b[2]) / 2 - 0.5:.1f}",  # pixel coordinates (see box_centre)
                f"{(b[1] + b[3]) / 2 - 0.5:.1f}",
            ]
        )
        row = [r.frame, r.box, r.cls, f"{r.confidence:.3f}", *size, *cells(r.p_cam)]
        if r.p_base is not None:
            row += cells(r.p_base)
        if r.p_tool is not None:
            row += cells(r.p_tool)
        rows.append([*row, f"{r.valid_ratio:.3f}", r.truth, r.status, r.reason])
    return csv_text(header, rows)


def write_check_csv(path: str | os.PathLike[str], check: HandEyeCheck) -> None:
    """Per-station errors of a hand-eye check: id, dx/dy/dz and |d| (mm) along the fixed
    frame's axes at the board point, rotation (deg)."""
    from calibkit.io import atomic_write, csv_text

    rows = [
        [
            e.id,
            *(f"{v:.4f}" for v in e.translation_mm),
            f"{e.position_mm:.4f}",
            f"{e.rotation_deg:.5f}",
        ]
        for e in check.stations
    ]
    with atomic_write(path, newline="") as fh:
        fh.write(csv_text(["id", "dx_mm", "dy_mm", "dz_mm", "position_mm", "rotation_deg"], rows))


def write_points_csv(path: str | os.PathLike[str], result: LocalizationResult) -> None:
    """Write :func:`points_csv` atomically."""
    from calibkit.io import atomic_write

    with atomic_write(path, newline="") as fh:
        fh.write(points_csv(result))


def write_fused_csv(path: str | os.PathLike[str], result: FusionResult) -> None:
    """The fused stream, one row per input row (to 0.1 µm), written atomically."""
    from calibkit.io import atomic_write, frame_csv

    with atomic_write(path, newline="") as fh:  # round() is much faster than float_format
        fh.write(frame_csv(result.rows.round(7), index=False))


def kinematic_file_document(
    run: KinematicRun, *, provenance: Provenance | None = None
) -> dict[str, object]:
    """The corrected robot table (``kind: robot``, loadable by every ``--robot``) with a
    ``calibration`` block: the identified row errors with 1σ (deg / mm), the fixed ones with
    the reason, residuals and held-out accuracy before / after, the hand-eye pair."""
    import numpy as np

    from calibkit.geometry import quat_xyzw_from_matrix

    res = run.result
    doc = res.table.to_dict(length_unit="m", angle_unit="rad")

    def unit(k: str) -> tuple[str, float]:
        return (
            ("deg", float(np.degrees(1.0))) if k.endswith(("dtheta", "dalpha")) else ("mm", 1000.0)
        )

    ident = {}
    for k, v in res.deltas.items():
        u, f = unit(k)
        ident[k] = {f"value_{u}": v * f, f"sigma_{u}": res.sigma[k] * f}

    def tf(T: np.ndarray) -> dict[str, object]:
        return {
            "translation_m": T[:3, 3].tolist(),
            "quaternion_xyzw": quat_xyzw_from_matrix(T[:3, :3]).tolist(),
        }

    tracker = res.setup == "tracker"
    xn, zn = ("T_ee_tool", "T_tracker_base") if tracker else handeye_frame_names(res.setup)

    def rms(v: tuple[float, float]) -> dict[str, object]:
        return {"translation_mm": v[0], "rotation_deg": None if tracker else v[1]}

    def held(v: tuple[float, float] | None) -> dict[str, float] | None:
        if v is None or not np.isfinite(v[0]):
            return None
        return {"nominal_table": v[0], "calibrated_table": v[1]}

    doc["calibration"] = {
        "method": "calibkit kinematic calibration: row errors identified with "
        + ("the tool point and the tracker pose (Gauss-Newton on tracker positions)" if tracker else
           "X and Z (errors-in-variables Gauss-Newton on board poses)")
        + ", identifiability by Gram-Schmidt on the Jacobian",
        "nominal_table": run.robot.name,
        "setup": res.setup,
        "stations": list(run.ids),
        "identified": ident,
        "fixed": dict(res.fixed),
        "condition_number": res.condition,
        "residual_rms_nominal": rms(res.rms_nominal),
        "residual_rms_calibrated": rms(res.rms_calibrated),
        "heldout_board_position_rms_mm": held(run.heldout_mm),
        "heldout_by_joint_region_rms_mm": held(run.heldout_cluster_mm),
        "test_session_board_position_rms_mm": None if run.test_session_mm is None else
        {"nominal_table": run.test_session_mm[0], "calibrated_table": run.test_session_mm[1],
         "stations": run.test_session_mm[2]},
        "noise": dict(res.noise),
        xn: tf(res.X),
        zn: tf(res.Z),
        "warnings": list(res.warnings),
    }  # fmt: skip
    doc.update(provenance or {})
    return doc
