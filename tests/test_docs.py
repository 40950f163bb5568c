"""The documentation builds as a Sphinx site with every warning an error (a broken link
between pages, a docstring reStructuredText cannot read, a module autodoc cannot import)."""

import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_the_docs_build_without_a_warning(tmp_path):
    out = tmp_path / "html"
    # -E: read every page afresh; the doctrees go to tmp_path, not into docs/
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "-q",
            "-E",
            "-b",
            "html",
            "-d",
            str(tmp_path / "doctrees"),
            str(DOCS),
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-4000:]
    assert "simuun.runs.Run" in (out / "api" / "simuun.html").read_text()
    assert "orchestrator.master" in (out / "api" / "orchestrator.html").read_text()
    validation = (out / "validation.html").read_text()
    assert all(f"Fig. {n}" in validation for n in (5, 8, 9, 10, 11, 12, 18)) and "Figs. 15-17" in validation
