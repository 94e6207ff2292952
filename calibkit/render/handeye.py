"""The hand-eye report: both transforms with 1σ, noise estimates, per-station residuals,
excluded stations and the leave-one-out verification."""

from __future__ import annotations

from pathlib import Path

from calibkit.render.document import Document
from calibkit.render.figures import new_figure, png_bytes
from calibkit.results import HandEyeResult, Provenance

__all__ = ["handeye_document", "stations_csv", "write_handeye_report"]


def write_handeye_report(
    result: HandEyeResult,
    folder: Path,
    *,
    command: str = "",
    provenance: Provenance | None = None,
) -> None:
    """Write the hand-eye report into ``folder``: ``report.md``, ``report.html``,
    ``residuals.png``, ``verification.png`` and ``stations.csv``."""
    doc = handeye_document(result, command=command)
    doc.write(folder, provenance=provenance, files={"stations.csv": stations_csv(result)})


def stations_csv(result: HandEyeResult) -> str:
    """``station, residual_translation_mm, residual_rotation_deg`` per station used."""
    from calibkit.io import csv_text

    rows = [[r.id, f"{r.translation_mm:.6f}", f"{r.rotation_deg:.6f}"] for r in result.residuals]
    return csv_text(["station", "residual_translation_mm", "residual_rotation_deg"], rows)


def handeye_document(result: HandEyeResult, *, command: str = "") -> Document:
    """The report as a :class:`~calibkit.render.document.Document`."""
    from calibkit.geometry import euler_from_matrix

    xn, _zn = result.names
    rep = Document(f"calibkit hand-eye report ({result.setup})")
    if command:
        rep.text(f"Command: `{command}`")
    rep.heading("Result")
    rows = []
    for T in (result.camera_pose, result.target_pose):
        ypr = euler_from_matrix(T.T[:3, :3], "ZYX", degrees=True)
        rows.append((T.name, *(float(v) for v in 1000 * T.T[:3, 3]), *(float(v) for v in ypr)))
    rep.table(["transform", "x mm", "y mm", "z mm", "yaw deg", "pitch deg", "roll deg"], rows)
    if result.std_translation_mm and result.std_rotation_deg:
        rep.text(
            f"1σ of {xn}: translation {', '.join(f'{v:.3f}' for v in result.std_translation_mm)} mm, "
            f"rotation {', '.join(f'{v:.4f}' for v in result.std_rotation_deg)} deg (method `{result.method}`)."
        )
    if result.noise:
        rep.text(
            "Noise estimated from the residuals: "
            + ", ".join(f"{k} = {v:.4g}" for k, v in result.noise.items())
            + "."
        )
    rep.text(
        f"Residual RMS over {len(result.residuals)} stations: {result.rms_translation_mm:.3f} mm, {result.rms_rotation_deg:.4f} deg."
    )
    v = result.verification
    if v is not None:
        rep.text(
            f"Leave-one-out (board pose predicted through the chain): median {v.position_mm.median:.3f} mm / "
            f"{v.rotation_deg.median:.4f} deg, max {v.position_mm.max:.3f} mm / {v.rotation_deg.max:.4f} deg."
        )
    rep.heading("Warnings")
    rep.bullets(result.warnings)
    rep.heading("Excluded stations")
    if result.excluded:
        rep.table(
            ["station", "reason", "angle mismatch deg", "pitch mismatch mm"],
            [(e.id, e.reason, e.median_angle_mismatch_deg, e.median_pitch_mismatch_mm) for e in result.excluded],
        )  # fmt: skip
    else:
        rep.text("None.")
    rep.figure(
        "residuals.png",
        "Per-station residuals; a station far above the others has a wrong pose or detection",
        _residual_figure(result),
    )
    if v is not None:
        rep.figure(
            "verification.png",
            "Each station predicted from all the others",
            _verification_figure(result),
        )
    return rep


def _residual_figure(result: HandEyeResult) -> bytes:
    ids = [r.id for r in result.residuals]
    fig = new_figure((max(6, 0.35 * len(ids) + 2), 5))
    axes = fig.subplots(2, 1, sharex=True)
    axes[0].bar(range(len(ids)), [r.translation_mm for r in result.residuals], color="#4a7ab5")
    axes[0].set_ylabel("translation [mm]")
    axes[1].bar(range(len(ids)), [r.rotation_deg for r in result.residuals], color="#b5764a")
    axes[1].set_ylabel("rotation [deg]")
    axes[1].set_xticks(range(len(ids)), ids, rotation=70, fontsize=7)
    axes[0].set_title(f"Per-station residual of {result.names[1]} (chain vs fixed transform)")
    fig.tight_layout()
    return png_bytes(fig)


def _verification_figure(result: HandEyeResult) -> bytes:
    assert result.verification is not None
    vs = result.verification.stations
    fig = new_figure((max(6, 0.35 * len(vs) + 2), 3.5))
    ax = fig.subplots()
    ax.bar(range(len(vs)), [s.position_mm for s in vs], color="#5a9a5a")
    ax.set_xticks(range(len(vs)), [s.id for s in vs], rotation=70, fontsize=7)
    ax.set_ylabel("held-out board position error [mm]")
    ax.set_title("Leave-one-out verification")
    fig.tight_layout()
    return png_bytes(fig)
