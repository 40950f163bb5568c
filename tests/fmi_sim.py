"""The Rust FMI host ``fmi-sim`` (crates.io), which the tests run our FMUs in.

Built once with ``cargo install`` into ``~/.cache/simuun/fmi-sim-<version>`` (about 8
minutes of compiling on 2 cores), under a lock so that two test workers or two checkouts
never build it at once. ``./venv-run pytest`` builds it before the tests start, so the
suite's own time does not include it; a test that needs it and finds it missing builds it
then. Its build needs cargo, gcc (for the C headers, stddef.h among them) and libclang
for bindgen, which the ``libclang`` wheel of the test extras provides.

    python tests/fmi_sim.py      # build it now (prints where it is)
"""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import sys
from pathlib import Path

VERSION = "0.7.0"


def _root() -> Path:
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "simuun"
    return cache / f"fmi-sim-{VERSION}"


def executable() -> Path:
    """The fmi-sim executable, built first when it is not there yet.

    Raises ``RuntimeError`` (with cargo's last words) when it cannot be built."""
    root = _root()
    exe = root / "bin" / "fmi-sim"
    root.parent.mkdir(parents=True, exist_ok=True)
    with open(root.parent / "fmi-sim.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if exe.is_file():
            return exe
        cargo = shutil.which("cargo") or str(Path.home() / ".cargo" / "bin" / "cargo")
        gcc = shutil.which("gcc")
        if not Path(cargo).is_file() or gcc is None:
            raise RuntimeError("building fmi-sim needs cargo (rustup.rs) and gcc")
        print(f"building the FMI host fmi-sim {VERSION} into {root} (once; about 8 minutes)", file=sys.stderr)
        import clang  # the libclang wheel

        headers = subprocess.run([gcc, "-print-file-name=include"], capture_output=True, text=True).stdout.strip()
        env = dict(
            os.environ,
            LIBCLANG_PATH=str(Path(clang.__file__).parent / "native"),
            BINDGEN_EXTRA_CLANG_ARGS=f"-I{headers}",
        )
        proc = subprocess.run(
            [cargo, "install", "--root", str(root), "fmi-sim", "--version", VERSION, "--locked"],
            env=env,
            capture_output=True,
            text=True,
            timeout=3600,
        )
        if proc.returncode != 0 or not exe.is_file():
            raise RuntimeError(f"cargo install fmi-sim {VERSION} failed:\n{proc.stderr[-4000:]}")
    return exe


if __name__ == "__main__":
    try:
        print(executable())
    except RuntimeError as exc:
        sys.exit(str(exc))
