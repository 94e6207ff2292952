"""Fusion on streams built independently of calibkit's vibration model (issue 18 A): the
effects real vibrating picking platforms show, drawn at random within their ranges, and
an oracle. This is the baseline the fusion work is measured against.

Streams: :func:`calibkit.synthetic.platform.platform_stream` (built independently of
calibkit's vibration model; see its docstring for every effect and range).

Printed per level (seeds 1..N), default settings: raw, uniform window, IMU-weighted window
(with the published α = exp(−λδ) weights beside it, the baseline), IMU + Kalman, + RTS
smoother (--smooth), and the **oracle** — the true camera rotation for compensation and
inverse-variance weights from the true noise over the same window (it is not robust to
outliers) — as 3D RMSE against the truth, the ratio final/oracle (target ≤ 1.2), and the
track count (target: 5).

Run: .venv/bin/python benchmarks/fusion_independent.py [--seeds 4] [--duration 60]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
import pandas as pd

from calibkit.evaluate import stage_errors
from calibkit.fusion import FusionOptions, fuse_points
from calibkit.synthetic.platform import T_IMU_CAM, platform_stream

STAGE_COLUMNS = ("raw", "window", "imu-window", "kalman", "smooth")


def run(level: str, seed: int, duration: float) -> dict[str, float]:
    """One stream: every stage with default settings (plus --smooth), the published-weights
    window (the baseline the estimated weights replace) and the oracle."""
    s = platform_stream(level, np.random.default_rng(seed), duration)
    rows = s["rows"]
    frame = [r[0] for r in rows]
    t = np.array([r[1] for r in rows])
    p = np.array([r[3] for r in rows])
    kidx = {f: i for i, f in enumerate(dict.fromkeys(frame))}
    fi = np.array([kidx[f] for f in frame])
    Tn = s["Tn"][fi]
    truth = pd.DataFrame({"frame": frame, "target": [str(r[2]) for r in rows]})
    truth[["x", "y", "z"]] = np.array([r[5] for r in rows])

    def fused(opts: FusionOptions) -> tuple[pd.DataFrame, pd.DataFrame]:
        df = fuse_points(frame, t, p, Tn, imu=s["imu"], T_imu_cam=T_IMU_CAM, params=opts)
        return df, stage_errors(df, truth).set_index("stage_id")

    df, st = fused(FusionOptions(smooth=True))
    _, pub = fused(FusionOptions(weights="published", lever_arm=False))
    # oracle: true pose, inverse-variance weights, the same window length per target
    Tt = s["Tf"][fi]
    pb = np.einsum("nij,nj->ni", Tt[:, :3, :3], p) + Tt[:, :3, 3]
    w = 1 / np.array([r[4] for r in rows]) ** 2
    tgt = np.array([r[2] for r in rows])
    K = FusionOptions().window
    err = []
    for j in np.unique(tgt):
        m = np.flatnonzero(tgt == j)
        for a in range(len(m)):
            sel = m[max(0, a - K + 1) : a + 1]
            est = (w[sel, None] * pb[sel]).sum(0) / w[sel].sum()
            err.append(1000 * np.linalg.norm(est - np.array(rows[m[a]][5])))
    out = {k: float(st.loc[k, "rmse_mm"]) for k in STAGE_COLUMNS}
    out["published"] = float(pub.loc["imu-window", "rmse_mm"])
    out["oracle"] = float(np.sqrt(np.mean(np.square(err))))
    out["tracks"] = int(df.attrs["model"]["tracks"])
    out["outliers_flagged"] = int((df["status"] == "outlier").sum())
    return out


def report(seeds: int, duration: float) -> bool:
    """Print the table per level; True when every target holds."""
    ok_all = True
    for level in ("moderate", "severe"):
        res = pd.DataFrame([run(level, s, duration) for s in range(1, seeds + 1)])
        m = res.mean()
        chain = [m[k] for k in STAGE_COLUMNS[:4]]
        order = all(a > b for a, b in itertools.pairwise(chain))
        ratio = m["kalman"] / m["oracle"]
        tracks_ok = bool((res["tracks"] == 5).all())
        ok_all &= order and ratio <= 1.2 and tracks_ok
        print(f"  {level} (mean of {seeds} seeds), 3D RMSE mm: raw {m['raw']:.1f}, uniform window {m['window']:.1f}, "
              f"IMU-weighted window {m['imu-window']:.1f} (published α weights: {m['published']:.1f}), "
              f"+ Kalman {m['kalman']:.1f}, + RTS smoother {m['smooth']:.1f}; oracle {m['oracle']:.1f}")  # fmt: skip
        print(f"    each stage better than the one before: {'yes' if order else 'NO'}; final / oracle {ratio:.2f} "
              f"(target <= 1.2); tracks {', '.join(map(str, res['tracks']))} (target 5); "
              f"outliers flagged per stream {', '.join(map(str, res['outliers_flagged']))}")  # fmt: skip
    return ok_all


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    print(__doc__.split("\n\n")[0])
    ok = report(args.seeds, args.duration)
    print(f"Target (each stage better, final <= 1.2x oracle, 5 tracks): {'PASS' if ok else 'MISS'}")


if __name__ == "__main__":
    main()
