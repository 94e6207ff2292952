"""The hostile-input corpus harness: a case builds its bad input from scratch in a fresh
folder and returns the command line; the harness runs it in-process and checks

* the exit code (2 unless the case says otherwise),
* one line on stderr, ``calibkit: error: …``, holding the case's words (warnings may
  precede it, each on its own ``calibkit: warning:`` line),
* no traceback,
* no file created, changed or deleted in the case folder (inputs and outputs live there),
  and the shared baseline untouched.

Cases are registered with :func:`case`; each has the command it exercises and the class
of defect it guards against (issue 15): ``data-loss``, ``injection``, ``hang``,
``traceback``, ``wrong-number``, ``option``, ``partial``.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import re
import signal
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

CLASSES = ("data-loss", "injection", "hang", "traceback", "wrong-number", "option", "partial")


@dataclass
class Base:
    """Valid inputs made once per session (synthetic, known answers); cases copy what they
    need into their own folder before making it bad."""

    root: Path
    cam: Path  # synth intrinsics folder: images/, target.yaml, camera_true.yaml
    camera: Path  # a valid ROS camera YAML (1280x720)
    he: Path  # synth handeye folder: robot_poses.csv, target_poses.csv, truth.yaml
    he_result: Path  # a hand-eye result YAML (eye-in-hand)
    scene: Path  # synth scene --eye-in-hand: depth/, rgb/, labels/, camera.yaml, truth.csv
    vib: Path  # synth scene --vibration --points-only: points.csv, imu.csv, T_imu_cam.yaml
    formats: dict[str, Path] = field(default_factory=dict)  # camera files by format


@dataclass
class Case:
    id: str
    command: str
    klass: str
    build: Callable[[Path, Base], list[str]]
    expect: tuple[str, ...]
    code: int = 2
    #: extra check after the run: (case folder, stdout) -> None
    after: Callable[[Path, str], None] | None = None
    #: run as a subprocess as an unprivileged user (permission cases; root may write anywhere)
    unprivileged: bool = False
    #: CPU seconds the run may use (a budget, not a wall-clock limit: a loaded machine
    #: slows a run down without making it use more CPU)
    timeout_s: int = 60


CASES: list[Case] = []


def case(
    command: str,
    klass: str,
    *expect: str,
    code: int = 2,
    after: Callable[[Path, str], None] | None = None,
    unprivileged: bool = False,
    name: str | None = None,
) -> Callable[[Callable[[Path, Base], list[str]]], Callable[[Path, Base], list[str]]]:
    """Register a case: ``expect`` are words the error line must hold (case-insensitive)."""
    assert klass in CLASSES, klass

    def deco(fn: Callable[[Path, Base], list[str]]) -> Callable[[Path, Base], list[str]]:
        cid = name or fn.__name__.removeprefix("c_")
        assert all((c.command, c.id) != (command, cid) for c in CASES), (
            f"duplicate case {command} {cid}"
        )
        CASES.append(Case(cid, command, klass, fn, expect, code, after, unprivileged))
        return fn

    return deco


def add(
    command: str,
    klass: str,
    cid: str,
    build: Callable[[Path, Base], list[str]],
    *expect: str,
    **kw: object,
) -> None:
    """Register a case built by a lambda (table rows)."""
    case(command, klass, *expect, name=cid, **kw)(build)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- snapshots


def snapshot(folder: Path, *, content: bool = True) -> dict[str, tuple[int, int, str]]:
    """Every file under ``folder`` (hidden ones too): size, mode and (with ``content``) SHA-256."""
    out: dict[str, tuple[int, int, str]] = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            try:
                st = p.lstat()
            except FileNotFoundError:
                continue
            h = ""
            if content and p.is_file() and not p.is_symlink() and _regular(st.st_mode):
                h = hashlib.sha256(p.read_bytes()).hexdigest()
            elif not content:
                h = str(st.st_mtime_ns)
            if p.is_dir() and not p.is_symlink():  # folders: present or not (cases chmod them)
                out[str(p.relative_to(folder))] = (0, 0, "")
                continue
            out[str(p.relative_to(folder))] = (st.st_size, st.st_mode, h)
    return out


def _regular(mode: int) -> bool:
    import stat

    return stat.S_ISREG(mode)


def diff(
    before: dict[str, tuple[int, int, str]], after: dict[str, tuple[int, int, str]]
) -> list[str]:
    new = sorted(set(after) - set(before))
    gone = sorted(set(before) - set(after))
    changed = sorted(k for k in set(before) & set(after) if before[k] != after[k])
    return (
        [f"new {k}" for k in new]
        + [f"deleted {k}" for k in gone]
        + [f"changed {k}" for k in changed]
    )


# --------------------------------------------------------------------------- running


class _Timeout(Exception):
    pass


def run_inprocess(argv: list[str], cwd: Path, timeout_s: int) -> tuple[int, str, str]:
    """Run ``calibkit argv`` in this process (in ``cwd``) within a CPU-time budget of
    ``timeout_s`` seconds (the process's CPU time, all threads: ITIMER_PROF), and 20 times
    that in wall time (ITIMER_REAL): a blocked read uses no CPU."""
    from calibkit.cli.main import main

    out, err = io.StringIO(), io.StringIO()

    def _alarm(signum: int, frame: object) -> None:
        raise _Timeout(f"calibkit {' '.join(argv)} used more than {timeout_s} s of CPU")

    import sys
    import tempfile

    def _stuck(signum: int, frame: object) -> None:
        raise _Timeout(f"calibkit {' '.join(argv)} ran longer than {20 * timeout_s} s")

    old = signal.signal(signal.SIGPROF, _alarm)
    old_real = signal.signal(signal.SIGALRM, _stuck)
    signal.setitimer(signal.ITIMER_PROF, timeout_s)
    signal.setitimer(signal.ITIMER_REAL, 20 * timeout_s)
    here = Path.cwd()
    native = tempfile.TemporaryFile()  # what C/C++ code writes to file descriptor 2
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        os.chdir(cwd)
        os.dup2(native.fileno(), 2)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(list(argv))
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGPROF, old)
        signal.signal(signal.SIGALRM, old_real)
        os.dup2(saved, 2)
        os.close(saved)
        os.chdir(here)
    native.seek(0)
    text = native.read().decode("utf-8", "replace")
    native.close()
    return code, out.getvalue(), err.getvalue() + text


def run_unprivileged(argv: list[str], cwd: Path, timeout_s: int) -> tuple[int, str, str]:
    """Run ``calibkit argv`` in a new process (fork + exec of ``child.py``) in which file
    permissions hold. Its CPU time is limited to ``timeout_s`` s (RLIMIT_CPU); a child that
    is still there after 20 times that in wall time is stuck without computing (a blocked
    read)."""
    import json
    import subprocess
    import sys

    child = Path(__file__).with_name("child.py")
    try:
        r = subprocess.run(
            [sys.executable, str(child), json.dumps(list(argv)), str(timeout_s)],
            cwd=cwd,
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            timeout=20 * timeout_s,
        )
    except subprocess.TimeoutExpired:
        raise _Timeout(f"calibkit {' '.join(argv)} ran longer than {timeout_s} s") from None
    if r.returncode == -signal.SIGXCPU:
        raise _Timeout(f"calibkit {' '.join(argv)} used more than {timeout_s} s of CPU")
    return r.returncode, r.stdout, r.stderr


def check(c: Case, code: int, out: str, err: str) -> None:
    """The one-line-error rule of issue 15."""
    assert "Traceback" not in err, err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("calibkit: error: ")]
    others = [ln for ln in lines if not ln.startswith(("calibkit: error: ", "calibkit: warning: "))]
    assert code == c.code, f"exit {code} (expected {c.code})\nstderr:\n{err}\nstdout:\n{out}"
    if c.code == 2:
        assert len(errors) == 1 and not others, f"not one error line:\n{err}"
        low = errors[0].lower()
        for word in c.expect:
            assert re.search(word.lower(), low), f"{word!r} not in: {errors[0]}"


# --------------------------------------------------------------------------- input builders


def write(d: Path, name: str, text: str | bytes) -> Path:
    """Write a file in the case folder (parents made); returns its path."""
    p = d / name
    p.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


def cp(src: Path, d: Path, name: str | None = None) -> Path:
    """Copy a baseline file or folder into the case folder."""
    import shutil

    dst = d / (name or src.name)
    dst.parent.mkdir(parents=True, exist_ok=True)
    if src.is_dir():
        shutil.copytree(src, dst)
    else:
        shutil.copyfile(src, dst)
    return dst


def fifo(d: Path, name: str) -> Path:
    """A named pipe: a reader that opens it waits for a writer forever."""
    p = d / name
    os.mkfifo(p)
    return p


def readonly(p: Path) -> Path:
    """Make a folder read-only (the unprivileged runner makes it so for root too)."""
    p.mkdir(parents=True, exist_ok=True)
    os.chmod(p, 0o555)
    return p


CAMERA_YAML = """\
image_width: {w}
image_height: {h}
camera_name: cam
camera_matrix: {{rows: 3, cols: 3, data: [{fx}, 0, {cx}, 0, {fy}, {cy}, 0, 0, 1]}}
distortion_model: plumb_bob
distortion_coefficients: {{rows: 1, cols: 5, data: [{k1}, 0.01, 0, 0, 0]}}
"""


def camera_yaml(d: Path, name: str = "camera.yaml", **kw: object) -> Path:
    """A ROS camera_info YAML (defaults: 1280x720, f 910 px, centred)."""
    v: dict[str, object] = {
        "w": 1280,
        "h": 720,
        "fx": 910.0,
        "fy": 908.0,
        "cx": 640.0,
        "cy": 360.0,
        "k1": -0.1,
    }
    v.update(kw)
    return write(d, name, CAMERA_YAML.format(**v))


def csv_text(header: list[str], rows: list[list[object]]) -> str:
    return "\n".join([",".join(header), *(",".join(str(c) for c in r) for r in rows)]) + "\n"


def png_header(width: int, height: int, *, bit_depth: int = 8, colour: int = 0) -> bytes:
    """A valid PNG of ``width`` x ``height`` whose pixels compress to almost nothing."""
    import struct
    import zlib

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + tag
            + data
            + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, colour, 0, 0, 0)
    bpp = {0: 1, 2: 3}[colour] * bit_depth // 8
    comp = zlib.compressobj(9)
    row = b"\x00" + b"\x00" * (width * bpp)
    data = (
        b"".join(comp.compress(row) for _ in range(min(height, 64))) + comp.flush()
    )  # truncated IDAT
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", data) + chunk(b"IEND", b"")
