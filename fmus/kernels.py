"""Compiled kernels an FMU carries beside its Python: a physics module's C source
``<name>.c``, which ``simuun/build.py`` compiles into ``<name>.so`` in the FMU's own
resources (self-contained: no compiler or Python package is needed where the FMU runs,
only the platform the FMU was built on).

A module whose inner loop is a kernel keeps the numpy form of the same equations: it is
what the monolithic reference integrates, what the tests compare the kernel with, and what
an FMU built where no C compiler was found runs, more slowly.
"""

from __future__ import annotations

import ctypes
from pathlib import Path


def load_kernel(module_file: str, name: str) -> ctypes.CDLL | None:
    """The compiled kernel ``name`` beside the module ``module_file`` (its ``__file__``),
    or None when the FMU was built without it. Called when the module is imported: a later
    FMU instance in the same process reuses the module, whose folder may be gone by then."""
    library = Path(module_file).with_name(f"{name}.so")
    if not library.is_file():
        return None
    return ctypes.CDLL(str(library))
