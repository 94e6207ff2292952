"""``calibkit handeye stream`` on streams as users have them (issue 32 item 4, issue 25
item 2): times compared as numbers, finite, sorted, repeated stamps dropped with a count,
the overlap checked before anything else, ``.tum`` files and ``--robot-format``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli
from test_posestream import _streams

from calibkit.geometry import quat_xyzw_from_matrix


def _tum(path: Path, t: np.ndarray, T: np.ndarray, *, fmt: str = "{:.6f}") -> Path:
    q = quat_xyzw_from_matrix(T[:, :3, :3])
    rows = [
        " ".join([fmt.format(ti), *(f"{v:.9f}" for v in (*Ti[:3, 3], *qi))])
        for ti, Ti, qi in zip(t, T, q, strict=True)
    ]
    path.write_text("# timestamp tx ty tz qx qy qz qw\n" + "\n".join(rows) + "\n")
    return path


@pytest.fixture(scope="module")
def streams() -> tuple[np.ndarray, ...]:
    tr, Tr, tc, N, _ = _streams("eye-in-hand", 4, offset=0.08)
    return tr, Tr, tc, N


def _run(tmp: Path, robot: Path, board: Path, *extra: str) -> tuple[int, str, str]:
    return run_cli(
        "handeye",
        "stream",
        "--setup",
        "eye-in-hand",
        "--robot-stream",
        str(robot),
        "--target-stream",
        str(board),
        "-o",
        str(tmp / "he.yaml"),
        *extra,
    )


def test_tum_suffix_and_repeated_stamps(tmp_path: Path, streams) -> None:
    tr, Tr, tc, N = streams
    # a repeated stamp printed with other digits (0.490000 vs 0.4900000), and reversed order
    t2 = np.concatenate([tr, tr[100:101]])
    T2 = np.concatenate([Tr, Tr[100:101]])
    robot = _tum(tmp_path / "robot.tum", t2[::-1], T2[::-1])
    text = robot.read_text().splitlines()
    text[1] = text[1].replace(text[1].split()[0], text[1].split()[0] + "0")
    robot.write_text("\n".join(text) + "\n")
    board = _tum(tmp_path / "board.tum", tc, N)
    code, _out, err = _run(tmp_path, robot, board, "--offset-s", "0.08")
    assert code == 0, err
    assert "1 pose(s) repeat an earlier time stamp" in err
    assert (tmp_path / "he.yaml").exists()


def test_format_option(tmp_path: Path, streams) -> None:
    tr, Tr, tc, N = streams
    robot = _tum(tmp_path / "robot.gt", tr, Tr)
    board = _tum(tmp_path / "board.gt", tc, N)
    code, _, err = _run(tmp_path, robot, board)
    assert_one_line_error(code, err, "format")
    code, _, err = _run(tmp_path, robot, board, "--robot-format", "tum", "--target-format", "tum")
    assert code == 0, err


@pytest.mark.parametrize(
    ("case", "words"),
    [
        ("nan-time", "finite"),
        ("inf-time", "finite"),
        ("one-row", "at least 3"),
        ("apart", "do not overlap"),
        ("offset-huge", "do not overlap"),
        ("offset-nan", "finite"),
    ],
)
def test_bad_streams_one_line(tmp_path: Path, streams, case: str, words: str) -> None:
    tr, Tr, tc, N = streams
    extra: list[str] = []
    t_r, t_c = tr.copy(), tc.copy()
    if case == "nan-time":
        robot = _tum(tmp_path / "robot.tum", t_r, Tr)
        lines = robot.read_text().splitlines()
        lines[5] = "nan " + lines[5].split(" ", 1)[1]
        robot.write_text("\n".join(lines) + "\n")
    elif case == "inf-time":
        robot = _tum(tmp_path / "robot.tum", t_r, Tr)
        lines = robot.read_text().splitlines()
        lines[5] = "inf " + lines[5].split(" ", 1)[1]
        robot.write_text("\n".join(lines) + "\n")
    elif case == "one-row":
        robot = _tum(tmp_path / "robot.tum", t_r[:1], Tr[:1])
    else:
        robot = _tum(tmp_path / "robot.tum", t_r, Tr)
    if case == "apart":
        t_c = t_c + 1000.0
    if case == "offset-huge":
        extra = ["--offset-s", "1e9"]
    if case == "offset-nan":
        extra = ["--offset-s", "nan"]
    board = _tum(tmp_path / "board.tum", t_c, N)
    code, _, err = _run(tmp_path, robot, board, *extra)
    assert_one_line_error(code, err, words)
    assert not (tmp_path / "he.yaml").exists()
