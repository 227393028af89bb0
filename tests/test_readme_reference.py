"""The README's case-file reference is the validators' own output (`ropefem spec`), not a copy that can drift."""

import re
from pathlib import Path

import pytest

from ropefem.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.parametrize("kind, marker", [("strand", "ropefem spec"), ("machine", "ropefem spec --kind machine")])
def test_readme_reference_matches_spec(kind, marker, capsys):
    assert main(["spec", "--kind", kind]) == 0
    generated = capsys.readouterr().out.strip()
    text = README.read_text(encoding="utf-8")
    m = re.search(rf"<!-- BEGIN {re.escape(marker)} -->\n(.*?)\n<!-- END {re.escape(marker)} -->", text, re.S)
    assert m, f"README lacks the '{marker}' block"
    assert m.group(1).strip() == generated, "README case reference is stale: paste the output of " + marker
