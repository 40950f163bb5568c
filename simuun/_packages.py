"""Run first by ``import simuun``: ``orchestrator`` and ``fmus`` come from beside simuun,
whatever folders the working folder holds."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path


def _own_packages() -> None:
    """Import ``orchestrator`` and ``fmus``, installed beside simuun, from there.

    A plain folder named like them in the working folder (a folder of FMU files called
    ``fmus``, say) is a namespace package to Python: a regular package found anywhere on
    ``sys.path`` wins over it, but an editable install's import hook, asked after the
    path, loses to it. A folder that is a Python package of the name is refused: one
    process cannot hold both.
    """
    root = Path(__file__).resolve().parent.parent
    for name in ("orchestrator", "fmus"):
        own = root / name / "__init__.py"
        found = sys.modules[name].__spec__ if name in sys.modules else importlib.util.find_spec(name)
        origin = found.origin if found is not None else None  # None: a namespace package, or nothing
        if not own.is_file() or (origin is not None and Path(origin).resolve() == own):
            continue
        if origin is not None:
            raise ImportError(
                f"{Path(origin).parent}: a Python package named {name} comes before simuun's own "
                f"({own.parent}) on the import path; rename it or work from another folder"
            )
        spec = importlib.util.spec_from_file_location(name, own)
        assert spec is not None and spec.loader is not None  # own is a .py file
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]  # as the import system does: no half-imported package stays
            raise


_own_packages()
