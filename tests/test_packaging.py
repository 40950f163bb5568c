"""The distribution as a user installs it: the wheel and the sdist carry everything the FMUs
need at run time (the C kernels, the wall layouts), and simuun installed from the wheel
alone, not the checkout, builds FMUs with their kernels, or says in one line that it cannot."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

import simuun

ROOT = Path(__file__).resolve().parents[1]
KERNELS = {"fmus/body_chain/chain_kernel.c", "fmus/body_chain/grounded_kernel.c", "fmus/cpg/neural_kernel.c"}


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    """The wheel and the sdist, built from a copy of the tracked files (the checkout keeps no build products)."""
    folder = tmp_path_factory.mktemp("dist")
    source = folder / "source"
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    for name in tracked.split("\n"):
        if name and (ROOT / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, source / name)
    subprocess.run(
        [sys.executable, "-m", "build", "--no-isolation", "--sdist", "--wheel", "--outdir", str(folder), str(source)],
        capture_output=True,
        check=True,
        timeout=300,
    )
    return folder


def members(path: Path) -> set[str]:
    if path.suffix == ".whl":
        return set(zipfile.ZipFile(path).namelist())
    with tarfile.open(path) as tar:  # simuun-0.2.0/fmus/... -> fmus/...
        return {name.split("/", 1)[1] for name in tar.getnames() if "/" in name}


def test_the_version_has_one_source():
    proc = subprocess.run([sys.executable, "-m", "simuun", "--version"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.strip() == f"simuun {simuun.__version__}"
    assert f"## {simuun.__version__}" in (ROOT / "CHANGELOG.md").read_text()


def test_the_wheel_and_the_sdist_carry_the_kernels_and_the_layouts(dist):
    layouts = {f"fmus/sensors/layouts/{p.name}" for p in (ROOT / "fmus/sensors/layouts").iterdir()}
    (wheel,) = dist.glob(f"simuun-{simuun.__version__}-*.whl")
    (sdist,) = dist.glob(f"simuun-{simuun.__version__}.tar.gz")
    for archive in (wheel, sdist):
        found = members(archive)
        assert KERNELS | layouts <= found, (archive.name, sorted(KERNELS | layouts - found))
        assert "simuun/cli/__main__.py" in found and "orchestrator/ssp/__init__.py" in found
    python = {name for name in members(wheel) if name.endswith(".py")}
    tracked = {
        str(p.relative_to(ROOT))
        for top in ("fmus", "orchestrator", "simuun")
        for p in (ROOT / top).rglob("*.py")
        if "__pycache__" not in p.parts
    }
    assert python == tracked


def run_installed(dist: Path, tmp_path: Path, path: str) -> subprocess.CompletedProcess:
    """``simuun swim`` from the wheel installed into a folder of its own, in an empty
    working folder, with ``path`` as PATH (the dependencies are this environment's)."""
    (wheel,) = dist.glob("simuun-*.whl")
    target = tmp_path / "installed"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    env = {**os.environ, "PYTHONPATH": str(target), "PATH": path}
    env.pop("CC", None)
    code = (
        "import runpy, sys, simuun; assert simuun.__file__.startswith(sys.argv[1]), simuun.__file__; "
        "sys.argv = ['simuun', 'swim', '--stop-time', '2', '--fmu-dir', 'fmus-built', '--json']; "
        "runpy.run_module('simuun', run_name='__main__')"
    )
    return subprocess.run(
        [sys.executable, "-c", code, str(target)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
    )


def test_simuun_installed_from_the_wheel_builds_its_fmus_with_their_kernels(dist, tmp_path):
    proc = run_installed(dist, tmp_path, os.environ["PATH"])
    assert proc.returncode == 0, proc.stderr
    body = next((tmp_path / "fmus-built").rglob("*.fmu"), None) and [
        name for fmu in (tmp_path / "fmus-built").rglob("*.fmu") for name in zipfile.ZipFile(fmu).namelist()
    ]
    assert body and any(name.endswith("chain_kernel.so") for name in body)
    assert "compiled kernel" not in proc.stderr


def test_without_a_c_compiler_it_says_so_in_one_line_and_runs_on_numpy(dist, tmp_path):
    bare = tmp_path / "bin"  # a PATH with no cc or gcc on it
    bare.mkdir()
    proc = run_installed(dist, tmp_path, str(bare))
    assert proc.returncode == 0, proc.stderr
    said = [line for line in proc.stderr.splitlines() if "no C compiler" in line]
    assert len(said) == 1, proc.stderr
    names = [name for fmu in (tmp_path / "fmus-built").rglob("*.fmu") for name in zipfile.ZipFile(fmu).namelist()]
    assert names and not any(name.endswith(".so") and "kernel" in name for name in names)
