"""Shared fixtures: paths to ../shared/datasets (tests using them skip when absent)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# Deadlines make property tests flaky on a loaded 2-core machine; correctness is what they test.
settings.register_profile("calibkit", deadline=None, print_blob=True)
settings.load_profile("calibkit")

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("CALIBKIT_SHARED", REPO.parent / "shared"))
DATASETS = SHARED / "datasets"


@pytest.fixture
def shared_datasets() -> Path:
    """The ../shared/datasets folder; skips the test when it is not there."""
    if not DATASETS.is_dir():
        pytest.skip(f"shared datasets not found at {DATASETS}")
    return DATASETS


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def run_cli(*args: str) -> tuple[int, str, str]:
    """Run the calibkit CLI in-process; returns (exit code, stdout, stderr)."""
    import contextlib
    import io

    from calibkit.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def assert_one_line_error(code: int, err: str, *needles: str) -> None:
    """Exit code 2, exactly one stderr line starting ``calibkit: error: ``, no traceback,
    and every needle in that line."""
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("calibkit: error: ")
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])
