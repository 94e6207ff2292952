"""CLI: help texts, exit codes, one-line errors, no partial outputs, lazy imports."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli

from calibkit.camera import CameraModel, load_camera, save_camera
from calibkit.cli.main import COMMANDS

HEAVY = ("pinocchio", "casadi", "rerun", "pandas", "cv2", "matplotlib", "scipy")


def _cam(tmp_path):
    cam = CameraModel(
        K=np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]]),
        dist=[0.1, -0.05, 0, 0, 0],
        model="plumb_bob",
        width=640,
        height=480,
    )
    p = tmp_path / "cam.yaml"
    save_camera(p, cam)
    return cam, p


def test_version():
    code, out, _ = run_cli("--version")
    assert code == 0 and "calibkit" in out


@pytest.mark.parametrize("cmd", [None, *sorted(COMMANDS)])
def test_help_has_examples(cmd):
    args = ["--help"] if cmd is None else [cmd, "--help"]
    code, out, _ = run_cli(*args)
    assert code == 0
    assert "Examples:" in out and "calibkit " in out.split("Examples:")[1]


@pytest.mark.parametrize(
    "snippet", ["import calibkit", "from calibkit.cli.main import main; main(['--help'])"]
)
def test_light_imports(snippet):
    code = f"import sys\n{snippet}\nprint('LOADED:' + ','.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    loaded = out.strip().splitlines()[-1].removeprefix("LOADED:")
    assert loaded == "", f"heavy modules imported at start-up: {loaded}"


def test_convert_camera_formats(tmp_path):
    cam, p = _cam(tmp_path)
    for name, extra in (
        ("c.xml", []),
        ("c.json", []),
        ("cv.yml", ["--to", "opencv"]),
        ("rs.json", ["--to", "realsense"]),
    ):
        code, _, err = run_cli("convert", str(p), str(tmp_path / name), *extra)
        assert code == 0, err
        assert load_camera(tmp_path / name).allclose(cam)


def test_convert_poses(tmp_path):
    src = tmp_path / "p.csv"
    src.write_text(
        "id,x_mm,y_mm,z_mm,qx,qy,qz,qw\na,100,0,0,0,0,0.7071067811865476,0.7071067811865476\n"
    )
    code, _, err = run_cli("convert", str(src), str(tmp_path / "m.csv"), "--to", "matrix")
    assert code == 0, err
    lines = (tmp_path / "m.csv").read_text().splitlines()
    assert lines[0].startswith("id,m00,m01")
    vals = [float(v) for v in lines[1].split(",")[1:]]
    assert vals[3] == pytest.approx(0.1) and vals[1] == pytest.approx(-1.0)
    code, _, _ = run_cli(
        "convert",
        str(tmp_path / "m.csv"),
        str(tmp_path / "e.csv"),
        "--to",
        "euler",
        "--euler-seq",
        "ZYX",
    )
    assert code == 0
    assert "euler_ZYX_1_deg" in (tmp_path / "e.csv").read_text()
    row = (tmp_path / "e.csv").read_text().splitlines()[1].split(",")
    assert float(row[4]) == pytest.approx(90.0)


def test_inspect(tmp_path, shared_datasets):
    _, p = _cam(tmp_path)
    code, out, _ = run_cli("inspect", str(p))
    assert code == 0
    assert "fx, fy:            500.0000, 500.0000 px" in out and "checks: ok" in out
    code, out, _ = run_cli(
        "inspect", str(shared_datasets / "opencv_chessboard_left_right" / "left_intrinsics.yml")
    )
    assert code == 0 and "535.9157" in out


def _assert_one_line_error(code, out, err, *needles):
    """Takes run_cli's (code, stdout, stderr)."""
    assert_one_line_error(code, err, *needles)


@pytest.mark.parametrize(
    "name,text,needle",
    [
        ("bad.yaml", "camera_matrix: [1, 2\n", "malformed YAML"),
        ("poses.csv", "x_m,y_m,z_m,qx,qy,qz\n0,0,0,0,0,0\n", "missing column(s) qw"),
        ("poses.csv", "x_m,y_m,z_m,qx,qy,qz,qw\n0,0,0,0,0,0,2\n", "quaternion is not unit"),
        (
            "poses.csv",
            ",".join(f"m{r}{c}" for r in range(4) for c in range(4))
            + "\n2,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1\n",
            "not rigid",
        ),
        ("poses.csv", "x_m,y_m,z_m,qx,qy,qz,qw\n0,NaN,0,0,0,0,1\n", "column y_m: value is NaN"),
    ],
)
@pytest.mark.parametrize("command", ["convert", "inspect"])
def test_bad_input_exit_2_and_no_output(tmp_path, name, text, needle, command):
    src = tmp_path / name
    src.write_text(text)
    out_path = tmp_path / ("out" + src.suffix)
    args = ["convert", str(src), str(out_path)] if command == "convert" else ["inspect", str(src)]
    code, out, err = run_cli(*args)
    _assert_one_line_error(code, out, err, str(src), needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == [name], "output or temp file left behind"


def test_missing_file_and_unknown_format(tmp_path):
    _assert_one_line_error(*run_cli("inspect", str(tmp_path / "nope.yaml")), "file not found")
    _, p = _cam(tmp_path)
    _assert_one_line_error(
        *run_cli("convert", str(p), str(tmp_path / "c.txt")), "cannot tell the camera format"
    )
    _assert_one_line_error(
        *run_cli("convert", str(p), str(tmp_path / "c.yaml"), "--to", "colmap"),
        "unknown camera format",
    )


def test_usage_error_exit_2():
    code, _, err = run_cli("convert")
    assert code == 2 and "Missing argument" in err


def test_console_script_exit_code(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("a: [\n")
    r = subprocess.run(
        [sys.executable, "-m", "calibkit.cli.main", "inspect", str(p)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert r.stderr.startswith("calibkit: error:") and "Traceback" not in r.stderr


def test_demo_runs(tmp_path):
    code, out, err = run_cli("--quiet", "demo", "-o", str(tmp_path / "demo"))
    assert code == 0, err
    assert "[done] camera model" in out and "[missing]" not in out
    assert (tmp_path / "demo" / "camera.yaml").is_file()
    # the summary table: calibration errors and localisation RMSE per method, then the report
    assert "intrinsics   fx" in out and "hand-eye     T_ee_cam" in out
    rows = {ln.split()[0]: ln.split() for ln in out.splitlines() if ln.startswith("    ")}
    sphere_3d, wc_3d = float(rows["sphere"][-1]), float(rows["weighted_centroid"][-1])
    assert sphere_3d < 8.0 and sphere_3d < 0.3 * wc_3d  # through the calibrated chain, mm
    report = tmp_path / "demo" / "report" / "report.html"
    assert f"report: {report}" in out and report.stat().st_size > 100_000
    # the report has a verdict and names its data folder, which exists (issue 26 B)
    md = (tmp_path / "demo" / "report" / "report.md").read_text()
    assert "## Verdict: PASS" in md
    assert ".tmp" not in md and "`../scene_data`" in md
    assert (tmp_path / "demo" / "scene_data").is_dir()
