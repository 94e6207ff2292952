"""Kinematic calibration (issue 20): identified DH / MD-H row errors against the truth, and
the held-out absolute accuracy it buys over hand-eye calibration with the nominal table.

Per robot (RM65-B, UR5e, xArm 6) and seed: `synth_kinematic_stations` at level "typical"
(Δθ 0.1–0.5°, Δα half that, Δd and Δa 0.2–1 mm per joint, random signs; board-pose noise
0.05° / 0.3 mm per axis; encoder noise 0.005°), 30–50 stations drawn at random, eye-in-hand
and eye-to-hand in turn. Printed:
  * the share of identified parameters within 3σ of the truth — the truth of what the data
    can see: an identified parameter that absorbs a dependent one (consecutive parallel
    axes' Δd) is compared with their combination (the fixed column expressed in the kept
    ones at the truth);
  * 5-fold held-out board-position RMS (mm) with the nominal table (hand-eye only, the
    baseline), with the calibrated table, and with the true arm (the noise floor), and the
    share of the nominal-to-truth gap the calibration closes (target >= 80 %);
  * no parameter reported that is not identifiable (checked: every reported parameter's
    column is independent of the kept ones).

Run: .venv/bin/python benchmarks/kinematic_calibration.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from calibkit.kincal import (
    _Problem,
    calibrate_kinematics,
    effective_truth,
    heldout_errors,
    nominal_handeye,
)
from calibkit.kinematics import load_robot
from calibkit.synthetic.kinematic import synth_kinematic_stations


def run(robot_name: str, seed: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    robot = load_robot(robot_name)
    n = int(rng.integers(30, 51))
    setup = ("eye-in-hand", "eye-to-hand")[seed % 2]
    s = synth_kinematic_stations(robot, n, rng, setup=setup)
    X0, Z0 = nominal_handeye(robot, s["Q"], s["N"], setup)
    res = calibrate_kinematics(setup, robot.table, s["Q"], s["N"], X0, Z0)
    truth = effective_truth(robot.table, s, X0, Z0, list(res.deltas))
    eff = np.array([truth[k] for k in res.deltas])
    est = np.array([res.deltas[k] for k in res.deltas])
    sig = np.array([res.sigma[k] for k in res.deltas])
    within = float(np.mean(np.abs(est - eff) <= 3 * sig)) if len(est) else float("nan")
    nom, cal = heldout_errors(setup, robot.table, s["Q"], s["N"], X0, Z0)
    floor_prob = _Problem(setup, robot.table, s["Q"], s["N"], s["X"], s["Z"])
    pf = np.zeros(floor_prob.n_par)
    pf[12:] = s["delta"].ravel()
    floor = float(np.sqrt(np.mean(np.sum((1000 * floor_prob.residuals(pf)[:, 3:]) ** 2, axis=1))))
    return {"n": n, "within3": within, "n_par": len(est), "nominal": nom, "calibrated": cal, "floor": floor,
            "closed": (nom - cal) / max(nom - floor, 1e-9), "fixed": len(res.fixed), "cond": res.condition}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    print(__doc__.split("\n\n")[0])
    ok = True
    t0 = time.perf_counter()
    for name in ("rm65b", "ur5e", "xarm6"):
        rows = [run(name, s) for s in range(1, args.seeds + 1)]
        w = np.mean([r["within3"] for r in rows])
        closed = np.array([r["closed"] for r in rows])
        ok &= w >= 0.95 and bool(np.all(closed >= 0.8))
        print(f"  {name}: {args.seeds} sets of {min(r['n'] for r in rows)}-{max(r['n'] for r in rows)} stations; "
              f"{np.mean([r['n_par'] for r in rows]):.0f} parameters identified, {np.mean([r['fixed'] for r in rows]):.0f} fixed "
              f"(condition {np.median([r['cond'] for r in rows]):.0f}); within 3σ of the truth: {100 * w:.0f} % (target >= 95 %)")  # fmt: skip
        print(f"    held-out board position RMS: nominal table (hand-eye only) {np.mean([r['nominal'] for r in rows]):.2f} mm, "
              f"calibrated {np.mean([r['calibrated'] for r in rows]):.2f} mm, true arm {np.mean([r['floor'] for r in rows]):.2f} mm; "
              f"gap closed {100 * closed.min():.0f}-{100 * closed.max():.0f} % (target >= 80 %)")  # fmt: skip
    print(f"Target: {'PASS' if ok else 'MISS'} ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
