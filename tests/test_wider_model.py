"""A wide lens calibrated with a pinhole model (issue 25 item 4): when the fisheye model's
held-out RMS on the same corners is clearly lower, the calibration says so."""

from __future__ import annotations

from pathlib import Path

from conftest import run_cli


def _calibrate(tmp: Path, preset: str) -> str:
    data = tmp / preset
    code, _, err = run_cli(
        "-q", "synth", "intrinsics", "--out", str(data), "--preset", preset, "--seed", "2"
    )
    assert code == 0, err
    code, out, err = run_cli(
        "intrinsics",
        "--target",
        str(data / "target.yaml"),
        "--images",
        str(data / "images"),
        "-o",
        str(tmp / f"{preset}.yaml"),
    )
    assert code == 0, err
    return out


def test_fisheye_suggested_on_a_wide_lens(tmp_path: Path) -> None:
    out = _calibrate(tmp_path, "fisheye")
    line = next(ln for ln in out.splitlines() if "wider model" in ln)
    held = [float(w) for w in line.replace("px", " ").split() if w.replace(".", "", 1).isdigit()]
    assert "--model fisheye" in line and held[0] < 0.8 * held[1], line


def test_no_suggestion_on_an_ordinary_lens(tmp_path: Path) -> None:
    assert "wider model" not in _calibrate(tmp_path, "clean")
