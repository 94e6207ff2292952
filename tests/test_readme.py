"""The README's test command is what CI runs."""

from __future__ import annotations

from conftest import REPO


def test_ci_runs_the_readme_test_command():
    readme = (REPO / "README.md").read_text()
    ci = (REPO / ".ci" / "run").read_text()
    block = (
        ci.split("# --- the README's test command (verbatim) ---\n")[1]
        .split("# --- end ---")[0]
        .strip()
    )
    assert block in readme
    assert "calibkit demo" in readme
