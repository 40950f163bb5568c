"""The house's habits, checked with every run of the suite: the whole tree passes ruff's
lint (pyflakes, pycodestyle, isort, bugbear, pyupgrade, numpy rules), is formatted as
ruff formats it, and passes mypy (strict on orchestrator and on simuun's public API),
each under its configuration in pyproject.toml."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def ruff(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ruff", *args], cwd=ROOT, capture_output=True, text=True)


def test_the_tree_passes_ruffs_lint():
    proc = ruff("check", "--output-format", "concise", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_tree_is_formatted():
    proc = ruff("format", "--check", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_tree_passes_mypy():
    # no file arguments: the files of [tool.mypy]; the cache in the system's temp folder,
    # shared by the runs of the suite (a warm run checks only what changed)
    cache = Path(tempfile.gettempdir()) / "simuun-mypy-cache"
    proc = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(cache)], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
