"""Forward-kinematics throughput: calibkit ``Robot.fk_many`` vs plain loops.

Baselines, same configurations, same process:
  1. plain numpy: a Python loop over configurations, each a product of per-joint 4x4
     DH matrices (what a hand-written FK script does);
  2. vectorised numpy: the per-joint DH matrices of all configurations at once,
     (m, 4, 4) @ (m, 4, 4) per joint — the best a numpy user writes by hand (target:
     fk_many at least as fast);
  3. pinocchio one configuration at a time (``Robot.fk`` in a loop).

Batched methods: the fastest of 5 runs (limits checked by fk_many).

Run: .venv/bin/python benchmarks/fk_speed.py [--n 100000] [--robot ur5e]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from calibkit.kinematics import load_robot


def plain_numpy_fk(table, q: np.ndarray) -> np.ndarray:
    """The textbook loop: one 4x4 per joint, multiplied in Python."""
    T = table.T_base_link0.copy()
    for i, j in enumerate(table.joints):
        th = j.theta_offset + q[i]
        ct, st = np.cos(th), np.sin(th)
        ca, sa = np.cos(j.alpha), np.sin(j.alpha)
        if table.convention == "dh":
            A = np.array(
                [
                    [ct, -st * ca, st * sa, j.a * ct],
                    [st, ct * ca, -ct * sa, j.a * st],
                    [0, sa, ca, j.d],
                    [0, 0, 0, 1.0],
                ]
            )
        else:
            A = np.array(
                [
                    [ct, -st, 0, j.a],
                    [st * ca, ct * ca, -sa, -sa * j.d],
                    [st * sa, ct * sa, ca, ca * j.d],
                    [0, 0, 0, 1.0],
                ]
            )
        T = T @ A
    return T @ table.T_flange


def vectorised_numpy_fk(table, Q: np.ndarray) -> np.ndarray:
    """All configurations at once: (m, 4, 4) DH matrices per joint, batched products."""
    m = len(Q)
    T = np.broadcast_to(table.T_base_link0, (m, 4, 4)).copy()
    for i, j in enumerate(table.joints):
        th = j.theta_offset + Q[:, i]
        ct, st = np.cos(th), np.sin(th)
        ca, sa = np.cos(j.alpha), np.sin(j.alpha)
        A = np.zeros((m, 4, 4))
        A[:, 3, 3] = 1.0
        if table.convention == "dh":
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, j.a * ct
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, j.a * st
            A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, j.d
        else:
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 3] = ct, -st, j.a
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st * ca, ct * ca, -sa, -sa * j.d
            A[:, 2, 0], A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = st * sa, ct * sa, ca, ca * j.d
        T = T @ A
    return T @ table.T_flange


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--robot", default="ur5e")
    ap.add_argument(
        "--pin-n",
        type=int,
        default=20_000,
        help="configurations for the pinocchio loop (extrapolated)",
    )
    args = ap.parse_args()
    robot = load_robot(args.robot)
    Q = robot.random_configurations(args.n, np.random.default_rng(0))
    robot.fk(Q[0])  # build the model outside the timing

    def best(f, reps: int = 5) -> tuple[np.ndarray, float]:
        """The result and the fastest of ``reps`` runs (first-touch page faults aside)."""
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            out = f()
            ts.append(time.perf_counter() - t0)
        return out, min(ts)

    T_batch, t_batch = best(lambda: robot.fk_many(Q))

    t0 = time.perf_counter()
    T_plain = np.stack([plain_numpy_fk(robot.table, q) for q in Q])
    t_plain = time.perf_counter() - t0

    T_vec, t_vec = best(lambda: vectorised_numpy_fk(robot.table, Q))

    m = min(args.pin_n, args.n)
    t0 = time.perf_counter()
    T_pin = np.stack([robot.fk(q, check_limits=False) for q in Q[:m]])
    t_pin = (time.perf_counter() - t0) * args.n / m

    err = max(
        np.abs(T_batch - T_plain).max(),
        np.abs(T_batch - T_vec).max(),
        np.abs(T_batch[:m] - T_pin).max(),
    )
    print(f"robot {robot.name}, {args.n} configurations ({robot.n_joints} joints)")
    print(
        f"  calibkit fk_many (batched numpy over pinocchio placements): {t_batch:8.3f} s  {args.n / t_batch:12.0f} configs/s"
    )
    print(
        f"  baseline plain numpy loop of 4x4 products:                 {t_plain:8.3f} s  {args.n / t_plain:12.0f} configs/s"
    )
    print(
        f"  baseline vectorised numpy (batched DH products):            {t_vec:8.3f} s  {args.n / t_vec:12.0f} configs/s"
        f"  -> fk_many / vectorised {t_batch / t_vec:.2f}x (target <= 1: {'PASS' if t_batch <= t_vec else 'MISS'})"
    )
    print(
        f"  pinocchio one at a time (Robot.fk loop, {m} extrapolated): {t_pin:8.3f} s  {args.n / t_pin:12.0f} configs/s"
    )
    print(
        f"  speed-up vs plain numpy loop: {t_plain / t_batch:.1f}x;  vs pinocchio loop: {t_pin / t_batch:.1f}x"
    )
    print(f"  max |difference| between methods: {err:.2e}")


if __name__ == "__main__":
    main()
