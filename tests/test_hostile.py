"""The hostile-input corpus (issue 15): every command, every class of defect.

Each case builds a bad input from scratch in its own folder and asserts exit code 2, one
line ``calibkit: error: …`` naming the problem, no traceback, and no file created,
changed or deleted. The cases live in ``tests/hostile/cases_*.py``; this module runs them
and checks the corpus covers every command and class.
"""

from __future__ import annotations

import collections
from pathlib import Path

import pytest
from conftest import run_cli
from hostile import (  # noqa: F401  (register cases)
    cases_files,
    cases_metrology,
    cases_robot,
    cases_round3,
)
from hostile.harness import (
    CASES,
    CLASSES,
    Base,
    check,
    diff,
    run_inprocess,
    run_unprivileged,
    snapshot,
)


@pytest.fixture(scope="session")
def base(tmp_path_factory: pytest.TempPathFactory) -> Base:
    root = tmp_path_factory.mktemp("hostile-base")

    def ok(*args: str) -> None:
        code, _, err = run_cli("-q", *args)
        assert code == 0, (args, err)

    ok("synth", "intrinsics", "--out", str(root / "cam"), "--views", "6", "--seed", "3")
    ok("synth", "handeye", "--setup", "eye-in-hand", "--out", str(root / "he"), "--seed", "3")
    ok(
        "handeye",
        "--setup",
        "eye-in-hand",
        "--method",
        "tsai",
        "--robot-poses",
        str(root / "he/robot_poses.csv"),
        "--target-poses",
        str(root / "he/target_poses.csv"),
        "-o",
        str(root / "he_result.yaml"),
    )
    ok(
        "synth",
        "scene",
        "--out",
        str(root / "scene"),
        "--eye-in-hand",
        "--frames",
        "3",
        "--objects",
        "2",
        "--seed",
        "3",
    )
    ok(
        "synth",
        "scene",
        "--out",
        str(root / "vib"),
        "--vibration",
        "moderate",
        "--duration-s",
        "2",
        "--points-only",
        "--seed",
        "3",
    )
    camera = root / "cam/camera_true.yaml"
    formats = {"ros": camera}
    for fmt, name in [
        ("opencv", "cam.xml"),
        ("json", "cam.json"),
        ("realsense", "cam_rs.json"),
        ("mrcal", "cam.cameramodel"),
    ]:
        ok("convert", str(camera), str(root / name), "--to", fmt)
        formats[fmt] = root / name
    b = Base(
        root,
        root / "cam",
        camera,
        root / "he",
        root / "he_result.yaml",
        root / "scene",
        root / "vib",
        formats,
    )
    for p in root.rglob("*"):  # cases must copy what they change
        if p.is_file():
            p.chmod(0o444)
    return b


@pytest.mark.parametrize("c", CASES, ids=[f"{c.command}-{c.klass}-{c.id}" for c in CASES])
def test_hostile(c, base: Base, tmp_path: Path) -> None:
    d = tmp_path / "case"
    d.mkdir()
    argv = c.build(d, base)
    before, base_before = snapshot(d), snapshot(base.root, content=False)
    run = run_unprivileged if c.unprivileged else run_inprocess
    code, out, err = run(argv, d, c.timeout_s)
    check(c, code, out, err)
    for p in d.rglob("*"):  # read-only folders made by the case
        if p.is_dir():
            p.chmod(0o755)
    changes = diff(before, snapshot(d))
    assert not changes, f"files changed: {changes}\nstderr: {err}"
    assert not diff(base_before, snapshot(base.root, content=False))
    if c.after is not None:
        c.after(d, out)


def test_corpus_covers_every_command_and_class() -> None:
    from calibkit.cli.main import COMMANDS

    assert len(CASES) >= 200
    by_cmd = collections.Counter(c.command for c in CASES)
    by_class = collections.Counter(c.klass for c in CASES)
    missing = sorted(set(COMMANDS) - set(by_cmd))
    assert not missing, f"no case for {missing}"
    assert set(CLASSES) <= set(by_class), by_class
