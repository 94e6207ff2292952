"""CSV formula injection (issue 32, item 2): ids, frame names, group labels and target ids
from input files reach calibkit's CSV outputs shielded (OWASP: a text cell that begins
with ``= + - @``, a tab or a carriage return and is not a number gets a leading ``'``),
numbers are never altered, and calibkit's own readers give the original text back.
"""

from __future__ import annotations

import ast
import csv
import shutil
from pathlib import Path

import pytest
from conftest import REPO, run_cli

from calibkit.io import FORMULA_START, csv_cell, csv_text, csv_uncell, read_csv_table

PAYLOADS = [
    '=HYPERLINK("http://evil.example/?d="&A2,"click")',
    "+cmd|' /C calc'!A0",
    "@SUM(1+1)*cmd|' /C calc'!A0",
    "-2+3+cmd|' /C calc'!A0",
    "\t=1+1",
    "\r=1+1",
    "'=already shielded",
]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _dangerous(folder: Path) -> list[str]:
    """Every CSV cell under ``folder`` a spreadsheet would run as a formula."""
    bad = []
    for p in sorted(folder.rglob("*.csv")):
        with open(p, newline="", encoding="utf-8") as fh:
            for r, row in enumerate(csv.reader(fh)):
                for cell in row:
                    if cell[:1] in FORMULA_START and not _is_number(cell):
                        bad.append(f"{p.name}:{r + 1}: {cell!r}")
    return bad


@pytest.mark.parametrize("text", [*PAYLOADS, "plain", "", "'quoted", "'", "a=b"])
def test_cell_round_trip(text: str) -> None:
    shielded = csv_cell(text)
    assert shielded[:1] not in FORMULA_START or shielded == ""
    assert csv_uncell(shielded) == text


@pytest.mark.parametrize("num", ["-1", "-0.25", "+3", "-1e-9", "-inf", "12", "-0"])
def test_numbers_never_altered(num: str) -> None:
    assert csv_cell(num) == num
    assert csv_cell(-1.5) == -1.5


def test_reader_restores_ids(tmp_path: Path) -> None:
    p = tmp_path / "t.csv"
    p.write_text(csv_text(["id", "v"], [[t, -1] for t in PAYLOADS]), encoding="utf-8")
    assert _dangerous(tmp_path) == []
    t = read_csv_table(p)
    # the reader strips cells; a payload's own leading tab / CR is inside the shield
    assert t.column("id") == PAYLOADS
    assert t.column("v") == ["-1"] * len(PAYLOADS)


def test_one_csv_writer() -> None:
    """No module but calibkit/io.py builds CSV itself (csv.writer, DataFrame.to_csv)."""
    offenders = []
    for p in sorted((REPO / "calibkit").rglob("*.py")):
        if p.name == "io.py" and p.parent.name == "calibkit":
            continue
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in (
                "to_csv",
                "writer",
                "DictWriter",
                "writerow",
                "writerows",
            ):
                offenders.append(f"{p.relative_to(REPO)}:{node.lineno} .{node.attr}")
    assert not offenders, offenders


@pytest.fixture(scope="module")
def he(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A hand-eye set whose first stations carry formula ids."""
    root = tmp_path_factory.mktemp("inj-he")
    code, _, err = run_cli("-q", "synth", "handeye", "--setup", "eye-in-hand", "--out", str(root))
    assert code == 0, err
    for name in ("robot_poses.csv", "target_poses.csv"):
        t = read_csv_table(root / name)
        rows = [list(r) for r in t.rows]
        for k, payload in enumerate(PAYLOADS[:4]):
            rows[k][t.index("id")] = payload
        (root / name).write_text(csv_text(list(t.header), rows), encoding="utf-8")
    return root


def test_handeye_report_and_verify(he: Path, tmp_path: Path) -> None:
    args = ["--robot-poses", str(he / "robot_poses.csv")]
    args += ["--target-poses", str(he / "target_poses.csv")]
    res = tmp_path / "he.yaml"
    code, _, err = run_cli(
        "-q",
        "handeye",
        "--setup",
        "eye-in-hand",
        *args,
        "-o",
        str(res),
        "--report",
        str(tmp_path / "rep"),
    )
    assert code == 0, err
    code, _, err = run_cli(
        "-q", "handeye", "verify", str(res), *args, "-o", str(tmp_path / "verify.csv")
    )
    assert code == 0, err
    assert _dangerous(tmp_path) == []
    ids = read_csv_table(tmp_path / "verify.csv").column("id")
    assert set(PAYLOADS[:4]) <= set(ids)


def test_fk_and_convert(he: Path, tmp_path: Path) -> None:
    rows = [[p, 0, 10 * k, 20, 0, 30, 0] for k, p in enumerate(PAYLOADS)]
    joints = tmp_path / "in" / "joints.csv"
    joints.parent.mkdir()
    cols = ["id", *(f"q{i}_deg" for i in range(1, 7))]
    joints.write_text(csv_text(cols, rows), encoding="utf-8")
    out = tmp_path / "out"
    out.mkdir()
    code, _, err = run_cli(
        "-q", "fk", "--robot", "rm65b", "--joints-csv", str(joints), "-o", str(out / "fk.csv")
    )
    assert code == 0, err
    code, _, err = run_cli(
        "-q", "convert", str(he / "robot_poses.csv"), str(out / "euler.csv"), "--to", "euler"
    )
    assert code == 0, err
    assert _dangerous(out) == []
    assert read_csv_table(out / "fk.csv").column("id") == PAYLOADS


def test_report_groups_and_ids(tmp_path: Path) -> None:
    header = ["target_id", "=cmd|' /C calc'!A0", "true_x", "true_y", "true_z"]
    header += ["pred_x", "pred_y", "pred_z"]
    rows = []
    for k in range(12):
        grp = PAYLOADS[k % 4]
        rows.append([PAYLOADS[k % len(PAYLOADS)] + str(k), grp, k, -k, 500 + k, k + 1, -k, 502])
    src = tmp_path / "in" / "errors.csv"
    src.parent.mkdir()
    src.write_text(csv_text(header, rows), encoding="utf-8")
    code, _, err = run_cli(
        "-q", "report", str(src), "-o", str(tmp_path / "rep"), "--group-by", header[1]
    )
    assert code == 0, err
    assert _dangerous(tmp_path / "rep") == []


def test_localize_and_evaluate_frame_names(tmp_path: Path) -> None:
    scene = tmp_path / "scene"
    code, _, err = run_cli(
        "-q",
        "synth",
        "scene",
        "--out",
        str(scene),
        "--frames",
        "2",
        "--objects",
        "2",
        "--trials",
        "2",
    )
    assert code == 0, err
    evil = "=HYPERLINK(1)"
    for sub, ext in (("depth", ".png"), ("labels", ".txt"), ("rgb", ".png")):
        for p in (scene / sub).glob(f"frame_000_t0{ext}"):
            shutil.move(p, p.with_name(evil + ext))
    for name in ("truth.csv", "boxes.csv"):
        t = read_csv_table(scene / name)
        rows = [list(r) for r in t.rows]
        for r in rows:
            if r[0] == "frame_000_t0":
                r[0] = evil
            if "target" in t.header:
                r[t.index("target")] = "@" + r[t.index("target")]
        (scene / name).write_text(csv_text(list(t.header), rows), encoding="utf-8")
    out = tmp_path / "out"
    out.mkdir()
    code, _, err = run_cli(
        "-q",
        "localize",
        "--camera",
        str(scene / "camera.yaml"),
        "--depth",
        str(scene / "depth"),
        "--boxes",
        str(scene / "labels"),
        "-o",
        str(out / "points.csv"),
    )
    assert code == 0, err
    assert evil in read_csv_table(out / "points.csv").column("frame")
    code, _, err = run_cli("-q", "evaluate", str(scene), "-o", str(out / "ev"))
    assert code == 0, err
    assert _dangerous(out) == []
