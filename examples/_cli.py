"""What every example shares: run the ``calibkit`` command line, read the files it
writes, print a fixed-width table. Nothing here touches calibkit's Python API: the
examples use the CLI exactly as a user's shell script would.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path


def _require_calibkit() -> None:
    """Stop in one line when this Python lacks calibkit (the system Python, a venv not
    activated): the examples run the installed ``calibkit`` and read its files."""
    from importlib.util import find_spec

    missing = [m for m in ("numpy", "yaml", "calibkit") if find_spec(m) is None]
    if missing:
        sys.exit(
            f"{sys.executable} does not have {', '.join(missing)}: run the example with the "
            "Python calibkit is installed in (README: . .venv/bin/activate, or .venv/bin/python "
            "examples/...)"
        )


_require_calibkit()

import numpy as np  # noqa: E402  (after the check: a clear line instead of a traceback)

EXAMPLES = Path(__file__).resolve().parent


def parse_args(name: str, doc: str | None) -> argparse.Namespace:
    """``--out DIR`` (default ``examples/out/<name>``), ``--quick`` (a reduced run, as
    the test suite uses), ``--seed``."""
    p = argparse.ArgumentParser(description=(doc or "").split("\n\n")[0])
    p.add_argument(
        "--out",
        type=Path,
        default=EXAMPLES / "out" / name,
        help="work folder (replaced files only)",
    )
    p.add_argument("--quick", action="store_true", help="a reduced run (fewer stations, frames)")
    p.add_argument("--seed", type=int, default=0)
    return p.parse_args()


def calibkit(*args: object, ok: Sequence[int] = (0,)) -> str:
    """Run ``calibkit ARGS`` (this interpreter's installation); print the command and
    return its stdout. A failing command stops the example with its message."""
    argv = [str(a) for a in args]
    print("$ calibkit " + " ".join(argv), flush=True)
    r = subprocess.run([sys.executable, "-m", "calibkit", *argv], capture_output=True, text=True)
    if r.returncode not in ok:
        sys.exit(f"calibkit {argv[0]} failed (exit {r.returncode}): {r.stderr.strip()}")
    return r.stdout


def rows(path: Path) -> list[dict[str, str]]:
    """The records of a CSV file that calibkit wrote (``#`` comment lines skipped)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def yaml_matrix(path: Path, key: str) -> np.ndarray:
    """The 4×4 ``matrix`` of transform ``key`` in a calibkit YAML file."""
    import yaml

    doc = yaml.safe_load(path.read_text())
    return np.array(doc[key]["matrix"] if isinstance(doc[key], dict) else doc[key], float)


def transform_error(T: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """Translation error (mm) and rotation error (deg) of ``T`` against ``T_true``."""
    dR = T[:3, :3].T @ T_true[:3, :3]
    ang = np.degrees(np.arccos(np.clip((np.trace(dR) - 1) / 2, -1.0, 1.0)))
    return float(1000 * np.linalg.norm(T[:3, 3] - T_true[:3, 3])), float(ang)


def bias(r: dict[str, str]) -> object:
    """A metrics row's signed bias (mm); "–" for the 3D row, whose errors are lengths
    (their mean is the MAE, not a bias)."""
    return "–" if r["axis"] == "3d" else float(r["bias_mm"])


def table(
    title: str, header: Sequence[str], body: Sequence[Sequence[object]], *, fmt: str = ".2f"
) -> None:
    """Print a table the way papers lay them out: a title, a rule, aligned columns."""
    cells = [[f"{v:{fmt}}" if isinstance(v, float) else str(v) for v in r] for r in body]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(header)]
    line = "  ".join("-" * w for w in widths)
    print(f"\n{title}\n{line}")
    print(
        "  ".join(
            h.rjust(w) if i else h.ljust(w)
            for i, (h, w) in enumerate(zip(header, widths, strict=True))
        )
    )
    print(line)
    for r in cells:
        print(
            "  ".join(
                c.rjust(w) if i else c.ljust(w)
                for i, (c, w) in enumerate(zip(r, widths, strict=True))
            )
        )
    print(line)


def write_camera(
    path: Path,
    *,
    size: tuple[int, int],
    K: Sequence[float],
    dist: Sequence[float] = (0, 0, 0, 0, 0),
) -> Path:
    """A camera file in the ROS ``camera_info`` YAML layout (what a user types in from a
    paper's printed intrinsics): ``K`` = fx, fy, cx, cy in pixels, plumb-bob distortion."""
    fx, fy, cx, cy = K
    path.parent.mkdir(parents=True, exist_ok=True)
    data = ", ".join(f"{v:g}" for v in dist)
    path.write_text(
        f"image_width: {size[0]}\nimage_height: {size[1]}\ncamera_name: {path.stem}\n"
        f"camera_matrix: {{rows: 3, cols: 3, data: [{fx}, 0, {cx}, 0, {fy}, {cy}, 0, 0, 1]}}\n"
        "distortion_model: plumb_bob\n"
        f"distortion_coefficients: {{rows: 1, cols: 5, data: [{data}]}}\n"
    )
    return path
