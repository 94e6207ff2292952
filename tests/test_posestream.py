"""Hand-eye from time-stamped pose streams (issue 19, item 17)."""

from __future__ import annotations

import numpy as np
import pytest

from calibkit.errors import DegenerateError
from calibkit.geometry import (
    transform_distance,
)
from calibkit.handeye import calibrate_handeye
from calibkit.posestream import estimate_stream_offset, stations_from_streams
from calibkit.synthetic.handeye import synth_handeye_streams


def _streams(setup: str, seed: int, offset: float, pause: float = 1.0, move: float = 1.5):
    """A robot visiting 12 poses, pausing at each; robot stream 200 Hz on its clock, board
    stream 20 Hz on the camera clock (t_robot = t_camera + offset), board noise."""
    s = synth_handeye_streams(
        setup, np.random.default_rng(seed), offset_s=offset, pause_s=pause, move_s=move
    )
    return s["t_robot"], s["T_base_ee"], s["t_cam"], s["T_cam_target"], {"X": s["X"], "Z": s["Z"]}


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
