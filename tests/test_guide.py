"""docs/guide.md runs as printed (issue 26 B): ``calibkit synth guide`` writes the files
its commands read, and every bash block of the guide runs in that folder, top to bottom;
then the README's Python snippets.

A block may be preceded by one directive line for this runner:
``<!-- rehearsal: in DIR -->`` runs it inside DIR of the rehearsal (§4b's kin/ and lt/),
``<!-- rehearsal: skip (why) -->`` skips it (at most two blocks may).
"""

from __future__ import annotations

import contextlib
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import REPO, run_cli

GUIDE = REPO / "docs" / "guide.md"
BLOCK = re.compile(r"(?:<!-- rehearsal: ([^>]*?) -->\n)?```(\w*)\n(.*?)```", re.S)


def guide_blocks() -> list[tuple[str, str, str]]:
    """(directive, language, body) of every fenced block of the guide, in order."""
    return [(d or "", lang, body) for d, lang, body in BLOCK.findall(GUIDE.read_text())]


def commands(body: str) -> list[list[str]]:
    """The command lines of a bash block: continuations joined, comments dropped."""
    out = []
    for line in body.replace("\\\n", " ").splitlines():
        argv = shlex.split(line, comments=True)
        if argv:
            out.append(argv)
    return out


def test_every_guide_command_is_calibkit_and_every_directive_is_known() -> None:
    blocks = guide_blocks()
    bash = [b for b in blocks if b[1] == "bash"]
    assert len(bash) >= 15
    skipped = [d for d, _, _ in bash if d.startswith("skip")]
    assert len(skipped) <= 2, skipped
    for d, _, body in bash:
        assert d == "" or re.fullmatch(r"in \w+|skip \(.+\)", d), d
        if not d.startswith("skip"):
            for argv in commands(body):
                assert argv[0] == "calibkit" and "..." not in argv, argv


def test_guide_yaml_and_csv_blocks_are_what_calibkit_reads(tmp_path: Path) -> None:
    """The robot table the guide shows loads (robot show, fk); the measured-table header
    is the one synth guide's trial.csv has."""
    from calibkit.synthetic.guide import trial_table

    yamls = [yaml.safe_load(b) for _, lang, b in guide_blocks() if lang == "yaml"]
    robot = next(y for y in yamls if y.get("kind") == "robot")
    (tmp_path / "my_scara.yaml").write_text(yaml.safe_dump(robot))
    code, out, err = run_cli("robot", "show", str(tmp_path / "my_scara.yaml"))
    assert code == 0 and "stroke" in out, err
    assert any("controller" in y for y in yamls)
    csv = next(b for _, lang, b in guide_blocks() if lang == "csv")
    rng = np.random.default_rng(0)
    assert trial_table(rng).splitlines()[0] == csv.splitlines()[0]


def test_rehearsal_pieces_read_back() -> None:
    """The rs-enumerate text reads as the camera it was written from; the vendor URDF's
    FK at tool0 equals the table's."""
    import tempfile

    from calibkit.camera import load_camera_document
    from calibkit.kinematics import load_robot, urdf_robot
    from calibkit.synthetic import INTRINSICS_PRESETS
    from calibkit.synthetic.guide import rs_enumerate_text, vendor_urdf

    cam = INTRINSICS_PRESETS["clean"].camera
    with tempfile.TemporaryDirectory() as td:
        p = Path(td) / "rs.txt"
        p.write_text(rs_enumerate_text(cam))
        got = load_camera_document(p, camera_name="Color 1280x720")[0]
        assert np.allclose(got.K, cam.K, atol=1e-9) and np.allclose(got.dist, cam.dist[:5])
        table = load_robot("ur5e")
        u = Path(td) / "my_arm.urdf"
        u.write_text(vendor_urdf(table.table))
        arm = urdf_robot(u, base="base_link", tip="tool0")
        q = np.random.default_rng(1).uniform(-2, 2, (5, 6))
        assert np.allclose(arm.fk_many(q), table.fk_many(q), atol=1e-9)


def _run_guide(ws: Path) -> dict[str, tuple[int, str, str]]:
    """Every command of the guide, in order, in ``ws``; returns command → result."""
    results: dict[str, tuple[int, str, str]] = {}
    for d, lang, body in guide_blocks():
        if lang != "bash" or d.startswith("skip"):
            continue
        with contextlib.chdir(ws / d.split()[1] if d.startswith("in ") else ws):
            for argv in commands(body):
                r = run_cli(*argv[1:])
                results[" ".join(argv)] = r
                assert r[0] == 0, (argv, r[2][-2000:])
    return results


@pytest.mark.slow
def test_the_guide_runs_top_to_bottom_on_its_rehearsal(tmp_path: Path) -> None:
    """About 5 min: synth guide, then every command of the guide as printed. The
    calibrations land on the rehearsal's truth: the intrinsics within 5σ of their own
    stated σ, the mount within 5σ plus 0.3 mm / 0.05° (the §2 intrinsics it is solved
    through are off by their own σ, which the hand-eye σ does not carry)."""
    from calibkit.camera import load_camera
    from calibkit.geometry import rotation_distance_deg

    ws = tmp_path / "rehearsal"
    code, _, err = run_cli("synth", "guide", "--out", str(ws))
    assert code == 0, err
    results = _run_guide(ws)
    assert len(results) >= 30
    true_cam = load_camera(ws / "truth" / "camera.yaml")
    doc = yaml.safe_load((ws / "camera.yaml").read_text())
    cam = load_camera(ws / "camera.yaml")
    for k, got, want in (("fx", cam.fx, true_cam.fx), ("cx", cam.cx, true_cam.cx)):
        assert abs(got - want) <= 5 * doc["std_validated"][k], (k, got, want)
    he = yaml.safe_load((ws / "handeye.yaml").read_text())
    truth = yaml.safe_load((ws / "truth" / "handeye.yaml").read_text())
    T, T_true = np.array(he["T_ee_cam"]["matrix"]), np.array(truth["T_ee_cam"])
    sig = he["uncertainty_1sigma"]
    dt = 1000 * np.abs(T[:3, 3] - T_true[:3, 3])
    assert np.all(dt <= 5 * np.array(sig["validated_translation_mm"]) + 0.3), dt
    assert (
        rotation_distance_deg(T[:3, :3], T_true[:3, :3])
        <= 5 * max(sig["validated_rotation_deg"]) + 0.05
    )
    # the README's library snippets run there as printed
    readme = (REPO / "README.md").read_text()
    snippets = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert len(snippets) >= 2
    with contextlib.chdir(ws):
        for code_text in snippets:
            exec(compile(code_text, "README.md", "exec"), {})
    # a clean rehearsal: the guide calls a good result one without warnings; the one it
    # announces is the tracker's (one point per station measures no orientation)
    announced = "the flange's orientation is not calibrated"
    noisy = {
        c: r[1] + r[2]
        for c, r in results.items()
        if "warning" in (r[1] + r[2]).lower() and "synth" not in c and announced not in r[1]
    }
    assert not noisy, noisy


def test_rehearsal_boards_are_the_repository_s() -> None:
    from calibkit.synthetic.guide import GUIDE_TARGETS
    from calibkit.targets import load_target

    for name, spec in GUIDE_TARGETS.items():
        assert load_target(REPO / "targets" / f"{name}.yaml").to_dict() == spec.to_dict(), name
