"""Outputs onto special files (issue 32, item 1): ``-o`` onto a character device, a named
pipe or a link to standard output is written through or refused in one line, and never
replaced by a regular file; a link to a regular file is followed (the link stays).

Every command with a file output is run against each kind. The device is a copy of
/dev/null made with mknod (root only, as CI runs), so a regression can never replace the
system's own /dev/null.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import REPO, run_cli

ROOT = os.geteuid() == 0


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("special-out")

    def ok(*args: str) -> None:
        code, _, err = run_cli("-q", *args)
        assert code == 0, (args, err)

    ok("synth", "handeye", "--setup", "eye-in-hand", "--out", str(root / "he"), "--seed", "5")
    ok(*_commands(root)["handeye"](str(root / "he.yaml")))  # the result verify and export read
    ok("synth", "scene", "--out", str(root / "scene"), "--frames", "2", "--objects", "2")
    (root / "joints.csv").write_text("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n0,10,20,0,30,0\n")
    return root


def _commands(d: Path) -> dict[str, Callable[[str], list[str]]]:
    he, scene = d / "he", d / "scene"
    board = REPO / "targets" / "checkerboard_9x6_25mm.yaml"
    return {
        "fk": lambda o: ["fk", "--robot", "rm65b", "--joints-csv", str(d / "joints.csv"), "-o", o],
        "convert-camera": lambda o: ["convert", str(scene / "camera.yaml"), o, "--to", "ros"],
        "convert-poses": lambda o: [
            "convert",
            str(he / "robot_poses.csv"),
            o,
            "--to",
            "euler",
        ],
        "handeye": lambda o: [
            "handeye",
            "--setup",
            "eye-in-hand",
            "--method",
            "tsai",
            "--robot-poses",
            str(he / "robot_poses.csv"),
            "--target-poses",
            str(he / "target_poses.csv"),
            "-o",
            o,
        ],
        "handeye-verify": lambda o: [
            "handeye",
            "verify",
            str(d / "he.yaml"),
            "--robot-poses",
            str(he / "robot_poses.csv"),
            "--target-poses",
            str(he / "target_poses.csv"),
            "-o",
            o,
        ],
        "localize": lambda o: [
            "localize",
            "--camera",
            str(scene / "camera.yaml"),
            "--depth",
            str(scene / "depth"),
            "--boxes",
            str(scene / "labels"),
            "-o",
            o,
        ],
        "export": lambda o: ["export", str(d / "he.yaml"), "--to", "ros2-static", "-o", o],
        "robot-convert": lambda o: ["robot", "convert", "ur5", o, "--to", "mdh"],
        "robot-export": lambda o: ["robot", "export", "ur5", "--to", "urdf", "-o", o],
        "target-render": lambda o: ["target", "render", str(board), "-o", o],
    }


COMMANDS = list(_commands(Path(".")))


def _no_traceback(code: int, err: str) -> None:
    assert "Traceback" not in err, err
    assert code in (0, 2), err
    if code == 2:
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith("calibkit: warning:")]
        assert len(lines) == 1 and lines[0].startswith("calibkit: error: "), err


@pytest.mark.skipif(not ROOT, reason="mknod needs root")
@pytest.mark.parametrize("cmd", COMMANDS)
def test_output_onto_character_device(cmd: str, data: Path, tmp_path: Path) -> None:
    dev = tmp_path / "null"
    os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    code, _, err = run_cli("-q", *_commands(data)[cmd](str(dev)))
    _no_traceback(code, err)
    st = dev.lstat()
    assert stat.S_ISCHR(st.st_mode) and st.st_rdev == os.makedev(1, 3), "device replaced"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"], "temporaries left"


@pytest.mark.parametrize("cmd", COMMANDS)
def test_output_onto_fifo(cmd: str, data: Path, tmp_path: Path) -> None:
    pipe = tmp_path / "pipe"
    os.mkfifo(pipe)
    got: list[bytes] = []

    def reader() -> None:
        with open(pipe, "rb") as fh:
            got.append(fh.read())

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    code, _, err = run_cli("-q", *_commands(data)[cmd](str(pipe)))
    _no_traceback(code, err)
    if t.is_alive():  # refused: nothing opened the pipe for writing; release the reader
        with open(pipe, "wb"):
            pass
    t.join(10)
    assert stat.S_ISFIFO(pipe.lstat().st_mode), "pipe replaced"
    if code == 0:
        assert got and got[0], "nothing written into the pipe"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


@pytest.mark.parametrize("cmd", COMMANDS)
def test_output_onto_link_to_stdout(cmd: str, data: Path, tmp_path: Path) -> None:
    link = tmp_path / "out"
    link.symlink_to("/proc/self/fd/1")
    code, _, err = run_cli("-q", *_commands(data)[cmd](str(link)))
    _no_traceback(code, err)
    assert link.is_symlink() and os.readlink(link) == "/proc/self/fd/1", "link replaced"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_dash_is_standard_output(data: Path) -> None:
    code, out, err = run_cli(*_commands(data)["fk"]("-"))
    assert code == 0, err
    lines = out.strip().splitlines()
    assert lines[0] == "x_m,y_m,z_m,qx,qy,qz,qw" and len(lines) == 2, out
    assert "wrote" in err  # the summary moves to stderr when the data is on stdout
    assert not Path("-").exists()


def test_link_to_regular_file_is_followed(data: Path, tmp_path: Path) -> None:
    real = tmp_path / "real.csv"
    real.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(real.name)
    code, _, err = run_cli("-q", *_commands(data)["fk"](str(link)))
    assert code == 0, err
    assert link.is_symlink() and real.read_text().startswith("x_m,")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.csv", "real.csv"]


def test_block_device_and_socket_refused(tmp_path: Path, data: Path) -> None:
    import socket

    sock = tmp_path / "sock"
    s = socket.socket(socket.AF_UNIX)
    try:
        s.bind(str(sock))
        code, _, err = run_cli(*_commands(data)["fk"](str(sock)))
        assert code == 2 and "socket" in err, err
        assert stat.S_ISSOCK(sock.lstat().st_mode)
    finally:
        s.close()
    if ROOT:
        blk = tmp_path / "blk"
        os.mknod(blk, 0o600 | stat.S_IFBLK, os.makedev(7, 200))
        code, _, err = run_cli(*_commands(data)["fk"](str(blk)))
        assert code == 2 and "block device" in err, err
        assert stat.S_ISBLK(blk.lstat().st_mode)


@pytest.mark.skipif(not ROOT, reason="mknod needs root")
def test_root_child_process_keeps_device(data: Path, tmp_path: Path) -> None:
    """As root in a child process (its own file descriptors, as a shell runs it)."""
    dev = tmp_path / "null"
    os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    argv = ["-q", *_commands(data)["fk"](str(dev))]
    # a new process (fork + exec), not os.fork() of this worker: a forked copy of a
    # process with threads can inherit a held lock and hang
    r = subprocess.run(
        [sys.executable, "-m", "calibkit", *argv],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        timeout=300,
    )
    assert r.returncode == 0
    assert stat.S_ISCHR(dev.lstat().st_mode)
    shutil.rmtree(tmp_path, ignore_errors=True)
