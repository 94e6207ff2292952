"""The fusion report of a :class:`~calibkit.results.FusionResult`: per-stage errors (when
the truth is known), the status counts, position over time per stage and the IMU motion
weights."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from calibkit.render.document import Document
from calibkit.render.figures import new_figure, png_bytes
from calibkit.results import FusionResult, Provenance

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["fusion_document", "write_fusion_report"]

#: Stage columns drawn over time: (column prefix, legend, line style).
_CURVES = (
    ("raw", "raw (robot pose)", {"color": "#bbbbbb", "lw": 0.8}),
    ("comp", "IMU-compensated", {"color": "#6b9bd1", "lw": 0.8}),
    ("win", "IMU-weighted window", {"color": "#d62728", "lw": 1.3}),
    ("kf", "+ Kalman", {"color": "k", "lw": 1.5}),
    ("rts", "+ RTS smoother", {"color": "#9467bd", "lw": 1.5}),
)


def write_fusion_report(
    result: FusionResult,
    folder: Path,
    *,
    command: str = "",
    provenance: Provenance | None = None,
) -> None:
    """Write ``report.md``, ``report.html``, ``positions.png``, ``weights.png`` and, with
    the truth, ``stages.csv`` and ``stages_by_motion.csv`` into ``folder``."""
    from calibkit.io import frame_csv

    files = {}
    if result.stages is not None:
        files["stages.csv"] = frame_csv(result.stages, index=False, float_format="%.4f")
    if result.stages_by_motion is not None and len(result.stages_by_motion):
        files["stages_by_motion.csv"] = frame_csv(
            result.stages_by_motion, index=False, float_format="%.4f"
        )
    fusion_document(result, command=command).write(folder, provenance=provenance, files=files)


def fusion_document(result: FusionResult, *, command: str = "") -> Document:
    """The report as a :class:`~calibkit.render.document.Document`."""
    df = result.rows
    rep = Document("calibkit fusion report")
    if command:
        rep.text(f"Command: `{command}`")
    rep.heading("Stream")
    t = df["t_s"].to_numpy()
    rep.text(
        f"- {len(df)} points over {t.max() - t.min():.2f} s, {result.n_tracks} track(s), points in the **{result.frame}** frame\n"
        f"- window {int(df['window_len'].min()) if len(df) else 0}–{int(df['window_len'].max()) if len(df) else 0} frames"
        + (
            f"; median motion intensity δ {np.nanmedian(df['delta']):.2f}"
            if np.isfinite(df["delta"]).any()
            else ""
        )
    )
    if result.model:
        from calibkit.render.text import model_line

        rep.text(
            "- " + model_line(result.model) + " — association, noise model and lever arm are "
            "estimated from this stream's own residuals (`calibkit.tracking`); outliers are kept "
            "out of every estimate and flagged in the CSV (`status` outlier)."
        )
    counts = df["status"].value_counts()
    rep.table(["status", "rows"], [(k, int(v)) for k, v in counts.items()])
    if "kf_status" in df.columns:
        kc = df["kf_status"].value_counts()
        rep.text("Kalman filter per row: " + ", ".join(f"{k} {int(v)}" for k, v in kc.items() if k))
    if result.stages is not None:
        rep.heading("Error per stage (3D, mm)")
        rep.table(
            ["stage", "n", "MAE", "STD", "RMSE", "max", "RMSE x", "RMSE y", "RMSE z"],
            [(r["stage"], int(r["n"]), r["mae_mm"], r["std_mm"], r["rmse_mm"], r["max_mm"],
              r["rmse_x_mm"], r["rmse_y_mm"], r["rmse_z_mm"]) for _, r in result.stages.iterrows()],
            decimals=2,
        )  # fmt: skip
        _no_gain(rep, result.stages)
        if result.object_size_mm:
            rep.text(
                f"Relative to the object size ({result.object_size_mm:g} mm): "
                + ", ".join(f"{r['stage_id']} MAE {r['rel_mae_pct']:.2f} %, RMSE {r['rel_rmse_pct']:.2f} %"
                            for _, r in result.stages.iterrows())
            )  # fmt: skip
        _by_motion(rep, result)
    tr0 = df[df["track"] == 0] if result.n_tracks else df.iloc[:0]
    if len(tr0):
        rep.heading("Plots")
        rep.figure(
            "positions.png",
            "Position of track 0 over time: raw per-frame points scatter with the vibration; the window and the filter hold still",
            _positions_figure(tr0),
        )
    if np.isfinite(df["delta"]).any():
        rep.figure(
            "weights.png",
            "Bursts of vibration raise δ and the detections' noise, and push their weights towards 0",
            _weights_figure(df, str(result.options.get("weights", ""))),
        )
    return rep


def _no_gain(rep: Document, stages: pd.DataFrame) -> None:
    """Say so when a stage does not beat the one before it (the per-frame IMU stage is
    compared with the raw points only, as it is not a refinement of the uniform window)."""
    chain = [r for _, r in stages.iterrows() if r["stage_id"] != "imu"]
    bad = [
        f"**{b['stage']}** ({b['rmse_mm']:.2f} mm) does not improve on {a['stage']} ({a['rmse_mm']:.2f} mm)"
        for a, b in itertools.pairwise(chain)
        if b["rmse_mm"] >= a["rmse_mm"]
    ]
    if bad:
        rep.text("On this stream: " + "; ".join(bad) + ".")


def _by_motion(rep: Document, result: FusionResult) -> None:
    """Errors per motion-intensity bin (rows) and stage (columns), 3D MAE / RMSE mm."""
    bm = result.stages_by_motion
    rep.heading("Error by motion intensity (3D, mm)")
    if bm is None or not len(bm):
        rep.text("No motion intensity δ (no IMU): no per-bin errors.")
        return
    rel = bool(result.object_size_mm)
    rep.text(
        "Each row falls in the bin of its frame's motion intensity δ = max(‖a‖/θ_a, ‖ω‖/θ_ω); "
        "lower edges inclusive. Cells: MAE / RMSE"
        + (" and the MAE relative to the object size" if rel else "")
        + ". Every statistic: `stages_by_motion.csv`."
    )
    stages = list(dict.fromkeys(bm["stage_id"]))
    rows = []
    for name, g in bm.groupby("motion", sort=False):
        first = g.iloc[0]
        hi = "∞" if not np.isfinite(first["delta_hi"]) else f"{first['delta_hi']:g}"
        cells = []
        for st in stages:
            r = g[g["stage_id"] == st].iloc[0]
            if int(r["n"]) == 0:
                cells.append("–")
                continue
            cell = f"{r['mae_mm']:.2f} / {r['rmse_mm']:.2f}"
            cells.append(cell + (f" ({r['rel_mae_pct']:.1f} %)" if rel else ""))
        rows.append((name, f"[{first['delta_lo']:g}, {hi})", int(g.iloc[0]["n"]), *cells))
    rep.table(["motion", "δ", "rows", *stages], rows)


def _positions_figure(tr0: pd.DataFrame) -> bytes:
    fig = new_figure((11, 7.5))
    axes = fig.subplots(3, 1, sharex=True)
    tt = tr0["t_s"].to_numpy()
    for ax, a in zip(axes, "xyz", strict=True):
        ref = np.nanmedian(tr0[f"raw_{a}_m"])
        for pre, lbl, kw in _CURVES:
            col = f"{pre}_{a}_m"
            if col in tr0.columns:
                ax.plot(tt, 1000 * (tr0[col].to_numpy() - ref), label=lbl, **kw)
        ax.set_ylabel(f"{a} − {1000 * ref:.1f} [mm]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=4, loc="upper right")
    axes[0].set_title("Track 0: position over time per stage (offset by the median raw position)")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    return png_bytes(fig)


def _weights_figure(df: pd.DataFrame, kind: str) -> bytes:
    fig = new_figure((11, 3.2))
    ax = fig.subplots()
    t = df["t_s"].to_numpy()
    ax.plot(t, df["delta"], color="#ff7f0e", lw=0.8, label="motion intensity δ")
    ax.set_ylabel("δ")
    ax2 = ax.twinx()
    if kind == "estimated" and "sigma_m" in df.columns:
        ax2.plot(t, 1000 * df["sigma_m"], color="#2ca02c", lw=0.8,
                 label="estimated noise σ per axis (weight 1/σ²)")  # fmt: skip
        ax2.set_ylabel("σ [mm]")
        ax2.set_ylim(bottom=0)
        title = "IMU motion intensity and the estimated noise of each detection"
    else:
        ax2.plot(t, df["alpha"], color="#2ca02c", lw=0.8, label="weight α = exp(−λδ)")
        ax2.set_ylabel("α")
        ax2.set_ylim(0, 1.05)
        title = "IMU motion intensity and frame weights"
    ax.set_xlabel("time [s]")
    ax.set_title(title)
    fig.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.07, 0.88))
    fig.tight_layout()
    return png_bytes(fig)
