"""The intrinsics report: camera with 1σ, per-view errors, residual field, coverage,
projection uncertainty, an undistorted sample image, rejections and warnings."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calibkit.detect import DetectionResult
from calibkit.render.document import Document
from calibkit.render.figures import new_figure, png_bytes
from calibkit.results import IntrinsicsResult, Provenance

__all__ = ["intrinsics_document", "per_view_csv", "write_intrinsics_report"]


def write_intrinsics_report(
    result: IntrinsicsResult,
    detection: DetectionResult,
    folder: Path,
    *,
    command: str = "",
    provenance: Provenance | None = None,
) -> None:
    """Write the intrinsics report into ``folder`` (which must exist).

    Files: ``report.md``, ``report.html``, ``per_view_error.png``, ``residuals.png``,
    ``coverage.png``, ``uncertainty.png``, ``undistorted_sample.png``, ``per_view.csv``.
    """
    doc = intrinsics_document(result, detection, command=command)
    doc.write(folder, provenance=provenance, files={"per_view.csv": per_view_csv(result)})


def per_view_csv(result: IntrinsicsResult) -> str:
    """``view, rms_px, sigma_px, n_points, method, tilt_deg`` per view used."""
    from calibkit.io import csv_text

    rows = []
    for v in result.per_view:
        sigma = float("nan") if v.sigma_px is None else v.sigma_px
        rows.append(
            [v.name, f"{v.rms_px:.6f}", f"{sigma:.6f}", v.n_points, v.method, f"{v.tilt_deg:.3f}"]
        )
    return csv_text(["view", "rms_px", "sigma_px", "n_points", "method", "tilt_deg"], rows)


def intrinsics_document(
    result: IntrinsicsResult, detection: DetectionResult, *, command: str = ""
) -> Document:
    """The report as a :class:`~calibkit.render.document.Document`."""
    cam = result.camera
    w, h = cam.size
    rep = Document("calibkit intrinsics report")
    if command:
        rep.text(f"Command: `{command}`")
    rep.heading("Camera")
    rows = [
        (n, float(result.params[i]), result.std[n], "px" if i < 4 else "")
        for i, n in enumerate(result.param_names)
    ]
    rep.table(["parameter", "value", "1σ", "unit"], rows)
    rep.text(
        f"Model `{cam.model}`, image {w} x {h} px. Reprojection RMS **{result.rms_px:.4f} px** over {result.n_points} corners "
        f"in {len(result.per_view)} views; corner noise σ̂ = {result.sigma_px:.4f} px per coordinate."
    )
    cv = result.cross_validation
    if cv is not None:
        rep.text(
            f"{cv.folds}-fold cross-validation: fx spread (std) {cv.fx_std_px:.3f} px, fy {cv.fy_std_px:.3f} px; "
            f"held-out reprojection RMS {cv.heldout_rms_px:.4f} px."
        )
    mc = result.model_check
    if mc is not None:
        rep.text(
            f"Model check ({mc.compared}): RMS {mc.rms_px:.4f} → {mc.alternative_rms_px:.4f} px; verdict: **{mc.verdict}**."
        )
    pu = result.projection_uncertainty
    if pu is not None:
        rep.text(
            f"Projection uncertainty (1σ, point at {pu.distance_m:.2f} m, camera frame fixed): centre {pu.centre_px:.3f} px, "
            f"image corners {pu.corners_px:.3f} px, worst {pu.max_px:.3f} px."
        )
    rep.heading("Warnings")
    rep.bullets(result.warnings)
    rep.heading("Views")
    weighted = any(v.sigma_px is not None for v in result.per_view)
    if weighted:
        rep.table(
            ["view", "RMS px", "noise σ px/coord (weight 1/σ²)", "points", "method", "tilt deg"],
            [(v.name, v.rms_px, "–" if v.sigma_px is None else v.sigma_px, v.n_points, v.method, v.tilt_deg)
             for v in result.per_view],
        )  # fmt: skip
    else:
        rep.text("Every corner weighted alike (no per-view noise weights).")
        rep.table(
            ["view", "RMS px", "points", "method", "tilt deg"],
            [(v.name, v.rms_px, v.n_points, v.method, v.tilt_deg) for v in result.per_view],
        )
    rejected = [(f.name, f.reason) for f in detection.failures] + [
        (v.name, v.reason) for v in result.rejected_views
    ]
    rep.heading("Rejected images and views")
    rep.table(["image", "reason"], rejected) if rejected else rep.text("None.")
    rep.text(f"{len(result.rejected_corners)} single corners rejected as outliers.")
    rep.figure("per_view_error.png", "Per-view reprojection RMS (px)", _per_view_figure(result))
    rep.figure(
        "residuals.png",
        "Residual of every corner, magnified; systematic swirls mean a wrong distortion model",
        _residual_figure(result),
    )
    if result.coverage is not None:
        rep.figure(
            "coverage.png",
            "Where the corners fell in the image (inliers)",
            _coverage_figure(result),
        )
    if pu is not None:
        rep.figure(
            "uncertainty.png",
            "1σ projection uncertainty from the intrinsics covariance",
            _uncertainty_figure(result),
        )
    sample = _undistorted_sample(result, detection)
    if sample is not None:
        name, png = sample
        rep.figure(
            "undistorted_sample.png",
            f"{name}: as captured (left) and undistorted (right); straight edges must look straight",
            png,
        )
    return rep


def _per_view_figure(result: IntrinsicsResult) -> bytes:
    fig = new_figure((max(6, 0.35 * len(result.per_view) + 2), 3.6))
    ax = fig.subplots()
    names = [v.name for v in result.per_view]
    vals = [v.rms_px for v in result.per_view]
    ax.bar(range(len(vals)), vals, color="#4a7ab5")
    ax.axhline(result.rms_px, color="k", ls="--", lw=1, label=f"overall {result.rms_px:.3f} px")
    ax.set_xticks(range(len(vals)), names, rotation=70, fontsize=7)
    ax.set_ylabel("reprojection RMS [px]")
    ax.set_title("Per-view reprojection error")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return png_bytes(fig)


def _residual_figure(result: IntrinsicsResult) -> bytes:
    w, h = result.camera.size
    pts, e = result.residuals.image_points, result.residuals.residual_px
    scale = 0.1 * min(w, h) / max(float(np.percentile(np.linalg.norm(e, axis=1), 99)), 1e-6)
    fig = new_figure((8, 8 * h / w + 0.6))
    ax = fig.subplots()
    ax.quiver(
        pts[:, 0], pts[:, 1], e[:, 0], e[:, 1], np.linalg.norm(e, axis=1),
        angles="xy", scale_units="xy", scale=1 / scale, cmap="viridis", width=0.002,
    )  # fmt: skip
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(f"Reprojection residuals (arrows x{scale:.0f})")
    fig.tight_layout()
    return png_bytes(fig)


def _coverage_figure(result: IntrinsicsResult) -> bytes:
    assert result.coverage is not None
    w, h = result.camera.size
    counts = result.coverage.counts
    gx, gy = result.coverage.grid_cols_rows
    fig = new_figure((7, 7 * h / w + 0.8))
    ax = fig.subplots()
    im = ax.imshow(counts, extent=(0, w, h, 0), cmap="magma", interpolation="nearest")
    for (r, c), n in np.ndenumerate(counts):
        ax.text(
            (c + 0.5) * w / gx, (r + 0.5) * h / gy, str(n), ha="center", va="center",
            color="w" if n < counts.max() / 2 else "k", fontsize=7,
        )  # fmt: skip
    fig.colorbar(im, ax=ax, label="corners per cell")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(f"Coverage: {100 * result.coverage.empty_fraction:.0f} % of cells empty")
    fig.tight_layout()
    return png_bytes(fig)


def _uncertainty_figure(result: IntrinsicsResult) -> bytes:
    pu = result.projection_uncertainty
    assert pu is not None
    w, h = result.camera.size
    fig = new_figure((7, 7 * h / w + 0.8))
    ax = fig.subplots()
    im = ax.imshow(pu.grid_px, extent=(0, w, h, 0), cmap="viridis", interpolation="bilinear")
    fig.colorbar(im, ax=ax, label="1σ projection uncertainty [px]")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(f"Projection uncertainty at {pu.distance_m:.2f} m")
    fig.tight_layout()
    return png_bytes(fig)


def _undistorted_sample(
    result: IntrinsicsResult, detection: DetectionResult
) -> tuple[str, bytes] | None:
    """The first view's image as captured beside its undistortion (PNG), if readable."""
    import cv2

    cam = result.camera
    w, h = cam.size
    sample = next((v for v in detection.views if v.path), None)
    if sample is None:
        return None
    img = cv2.imread(sample.path, cv2.IMREAD_GRAYSCALE)
    if img is None or img.shape != (h, w):
        return None
    und = cam.undistort_image(img)
    both = np.hstack([img, np.full((h, 8), 255, np.uint8), und])
    scale_img = min(1.0, 1600 / both.shape[1])
    both = cv2.resize(both, None, fx=scale_img, fy=scale_img, interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".png", both)
    return (sample.name, buf.tobytes()) if ok else None
