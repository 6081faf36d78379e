"""The validation harness cannot rot: every script runs at its tiny size and
writes a report stating the numbers it measured."""

import re
import sys
from pathlib import Path

import pytest

VALIDATION = Path(__file__).resolve().parent.parent / "validation"
sys.path.insert(0, str(VALIDATION))

import run_all  # noqa: E402


@pytest.mark.parametrize(
    ("script", "extra"),
    run_all.SCRIPTS,
    ids=[" ".join([script.__name__, *extra]) for script, extra in run_all.SCRIPTS],
)
def test_every_script_runs_at_its_tiny_size(tmp_path, script, extra):
    path = script.main([*extra, "--size", "tiny", "--out", str(tmp_path)])
    text = path.read_text()
    numbers = re.findall(r"^- .+: (-?[0-9.]+(?:e[-+]?\d+)?)", text, flags=re.M)
    assert len(numbers) >= 3
    for figure in re.findall(r"\]\(([^)]+\.png)\)", text):
        assert (tmp_path / figure).stat().st_size > 1000
    assert "--size tiny" in text
