"""Hand-eye from time-stamped pose streams (issue 19, item 17)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from calibkit.errors import DegenerateError
from calibkit.geometry import (
    invert_transform,
    make_transform,
    matrix_from_rotvec,
    transform_distance,
)
from calibkit.handeye import calibrate_handeye
from calibkit.posestream import estimate_stream_offset, stations_from_streams
from calibkit.synthetic import synth_handeye_stations


def _streams(setup: str, seed: int, offset: float, pause: float = 1.0, move: float = 1.5):
    """A robot visiting 12 poses, pausing at each; robot stream 200 Hz on its clock, board
    stream 20 Hz on the camera clock (t_robot = t_camera + offset), board noise."""
    rng = np.random.default_rng(seed)
    st, truth = synth_handeye_stations(setup, 12, rng)
    P = np.array([s.T_base_ee for s in st])
    key_t, key_T = [], []
    t = 0.0
    for k in range(len(P)):
        key_t += [t, t + pause]
        key_T += [P[k], P[k]]
        t += pause + move
    key_t, key_T = np.array(key_t), np.array(key_T)
    tr = np.arange(0, key_t[-1], 1 / 200)
    # smooth moves: slerp between consecutive keys with a smoothstep time warp
    seg = np.clip(np.searchsorted(key_t, tr, side="right") - 1, 0, len(key_t) - 2)
    u = (tr - key_t[seg]) / (key_t[seg + 1] - key_t[seg])
    u = u * u * (3 - 2 * u)
    Tr = np.empty((len(tr), 4, 4))
    for k in np.unique(seg):
        m = seg == k
        sl = Slerp([0, 1], Rotation.from_matrix(key_T[k : k + 2, :3, :3]))
        Tr[m, :3, :3] = sl(u[m]).as_matrix()
        Tr[m, :3, 3] = (1 - u[m])[:, None] * key_T[k, :3, 3] + u[m][:, None] * key_T[k + 1, :3, 3]
        Tr[m, 3] = (0, 0, 0, 1)
    tc = np.arange(0.05, key_t[-1] - 0.2 - offset, 1 / 20)
    Tbe = np.array([Tr[min(round((x + offset) * 200), len(tr) - 1)] for x in tc])
    M = Tbe if setup == "eye-in-hand" else invert_transform(Tbe)
    N = invert_transform(truth["X"]) @ invert_transform(M) @ truth["Z"]
    for k in range(len(N)):
        N[k] = N[k] @ make_transform(
            matrix_from_rotvec(rng.normal(0, np.radians(0.05), 3)), rng.normal(0, 3e-4, 3)
        )
    return tr, Tr, tc, N, truth


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_clock_offset_and_still_segments(setup: str) -> None:
    tr, Tr, tc, N, truth = _streams(setup, 3, offset=0.137)
    off, corr = estimate_stream_offset(tr, Tr, tc, N)
    assert abs(off - 0.137) < 0.005 and corr > 0.8, (off, corr)
    res = stations_from_streams(tr, Tr, tc, N)
    assert len(res.stations) == 12 and res.estimated
    he = calibrate_handeye(list(res.stations), setup=setup)
    mm, deg = transform_distance(he.camera_pose.T, truth["X"])
    assert mm < 1.0 and deg < 0.1, (mm, deg)


def test_all_poses_mode_and_no_pause() -> None:
    tr, Tr, tc, N, _ = _streams("eye-in-hand", 4, offset=-0.08, pause=0.0, move=2.0)
    with pytest.raises(DegenerateError, match="never stays still"):
        stations_from_streams(tr, Tr, tc, N)
    res = stations_from_streams(tr, Tr, tc, N, mode="all")
    assert abs(res.offset_s + 0.08) < 0.005 and len(res.stations) > 100


def test_handeye_stream_cli(tmp_path) -> None:
    from conftest import assert_one_line_error, run_cli

    from calibkit.geometry import quat_xyzw_from_matrix

    tr, Tr, tc, N, _ = _streams("eye-in-hand", 5, offset=0.21)

    def tum(path, t, T):
        q = quat_xyzw_from_matrix(T[:, :3, :3])
        with open(path, "w") as fh:
            for k in range(len(t)):
                fh.write(
                    f"{t[k]:.6f} " + " ".join(f"{v:.12g}" for v in (*T[k, :3, 3], *q[k])) + "\n"
                )

    tum(tmp_path / "robot.txt", tr, Tr)
    tum(tmp_path / "board.txt", tc, N)
    code, out, err = run_cli("handeye", "stream", "--setup", "eye-in-hand", "--robot-stream", str(tmp_path / "robot.txt"),
                             "--target-stream", str(tmp_path / "board.txt"), "-o", str(tmp_path / "he.yaml"))  # fmt: skip
    assert code == 0, err
    assert "clock offset t_robot = t_camera +0.2" in out and "12 stations (still)" in out
    code, _, err = run_cli("handeye", "stream", "--setup", "eye-in-hand", "--robot-stream", str(tmp_path / "robot.txt"),
                           "--target-stream", str(tmp_path / "board.txt"), "--offset-s", "soon", "-o", str(tmp_path / "x.yaml"))  # fmt: skip
    assert_one_line_error(code, err, "--offset-s")
