"""An estimator's parameter sweep (``calibkit evaluate --sweep``): the grid as a table,
a heat-map (two parameters) or a curve (one), and the optimum."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calibkit.render.document import Document, Figure
from calibkit.render.figures import new_figure, png_bytes
from calibkit.results import ParameterSweep

__all__ = ["sweep_document", "sweep_figure", "write_sweep"]


def sweep_figure(sweep: ParameterSweep) -> Figure:
    """RMSE over the grid: a heat-map with the optimum marked, or a curve for one parameter."""
    t = sweep.table
    fig = new_figure((6.4, 4.6))
    ax = fig.add_subplot(1, 1, 1)
    names = sweep.parameters
    if len(names) == 2:
        a, b = names
        xs, ys = np.sort(t[a].unique()), np.sort(t[b].unique())
        grid = (
            t.pivot_table(index=b, columns=a, values="rmse_3d_mm")
            .reindex(index=ys, columns=xs)
            .to_numpy()
        )

        def edges(v: np.ndarray) -> tuple[float, float]:  # cells centred on their values
            h = 0.5 * (v[1] - v[0]) if len(v) > 1 else 0.5
            return float(v[0] - h), float(v[-1] + h)

        im = ax.imshow(
            grid, origin="lower", aspect="auto", cmap="viridis", extent=(*edges(xs), *edges(ys))
        )
        fig.colorbar(im, ax=ax, label="3D RMSE (mm)")
        ax.plot(
            [sweep.best[a]],
            [sweep.best[b]],
            "r*",
            ms=14,
            label=f"optimum {sweep.best_rmse_mm:.2f} mm",
        )
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        ax.legend(loc="upper right")
    else:
        (a,) = names
        s = t.sort_values(a)
        ax.plot(s[a], s["rmse_3d_mm"], "o-", label="3D RMSE")
        ax.plot(s[a], s["median_3d_mm"], "s--", label="median 3D error")
        ax.axvline(sweep.best[a], color="r", lw=1, label=f"optimum {sweep.best_rmse_mm:.2f} mm")
        ax.set_xlabel(a)
        ax.set_ylabel("error (mm)")
        ax.legend()
    ax.set_title(f"{sweep.method}: error against the true {sweep.truth}, {sweep.frame} frame")
    fig.tight_layout()
    return Figure("sweep.png", f"{sweep.method}: 3D RMSE over {' × '.join(names)}", png_bytes(fig))


def sweep_document(sweep: ParameterSweep) -> Document:
    """The sweep as a report section: the optimum, the figure, the table."""
    doc = Document(f"Parameter sweep: {sweep.method}")
    best = ", ".join(f"{k} = {v:g}" for k, v in sweep.best.items())
    doc.blocks.append(
        f"Lowest 3D RMSE **{sweep.best_rmse_mm:.2f} mm** at {best} (errors against the true {sweep.truth})."
    )
    doc.blocks.append(sweep_figure(sweep))
    cols = [*sweep.parameters, "n", "rmse_3d_mm", "mae_3d_mm", "median_3d_mm"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in sweep.table.iterrows():
        lines.append(
            "| "
            + " | ".join(
                f"{r[c]:g}" if c in sweep.parameters or c == "n" else f"{r[c]:.2f}" for c in cols
            )
            + " |"
        )
    doc.blocks.append("\n".join(lines))
    return doc


def write_sweep(folder: Path, sweep: ParameterSweep) -> None:
    """``sweep.csv`` (the grid), ``sweep.png``, ``sweep.md`` / ``sweep.html`` into ``folder``."""
    from calibkit.io import atomic_write, frame_csv

    doc = sweep_document(sweep)
    with atomic_write(folder / "sweep.csv", newline="") as fh:
        fh.write(frame_csv(sweep.table, index=False, float_format="%.6g"))
    for f in doc.figures:
        with atomic_write(folder / f.file, "wb") as fh:
            fh.write(f.png)
    for name, text in (("sweep.md", doc.markdown()), ("sweep.html", doc.html())):
        with atomic_write(folder / name) as fh:
            fh.write(text)
