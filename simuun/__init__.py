"""simuun: the SIMUUN report's systems as models that run themselves, built from the
``fmus`` FMUs and co-simulated by the ``orchestrator``.

    >>> import math, simuun
    >>> run = simuun.Swimmer(amplitude=math.radians(45), frequency=1.5).run(stop_time=15)
    >>> run.metrics.U, run.metrics.efficiency
    >>> table = simuun.sweep(simuun.Swimmer(), vary={"amplitude": [0.2, 0.4, 0.6]})

- models: :class:`Swimmer`, :class:`CpgSwimmer` (sections 3-4, 6), :class:`Crawler` (2.2),
  :class:`Centering` (5), :class:`Group` (several bodies), :class:`SystemFile` (any SSP system);
- :class:`~simuun.runs.Run` and :class:`~simuun.runs.Metrics`: what a run gives;
- :func:`sweep`: parameter studies on model objects, as pandas DataFrames;
- :mod:`simuun.experiments`: the report's studies, their tables and figures;
- :mod:`simuun.metrics`, :mod:`simuun.figures`, :mod:`simuun.monolithic` (the reference),
  :mod:`simuun.build` (the FMUs); :mod:`simuun.cli` is the ``simuun`` command.
"""

__version__ = "0.2.0"  # the package's version (pyproject.toml reads it); CHANGELOG.md says what changed


def _own_packages() -> None:
    """Import ``orchestrator`` and ``fmus``, installed beside simuun, from there.

    A plain folder named like them in the working folder (a folder of FMU files called
    ``fmus``, say) is a namespace package to Python: a regular package found anywhere on
    ``sys.path`` wins over it, but an editable install's import hook, asked after the
    path, loses to it. A folder that is a Python package of the name is refused: one
    process cannot hold both.
    """
    import importlib.util
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    for name in ("orchestrator", "fmus"):
        own = root / name / "__init__.py"
        found = sys.modules[name].__spec__ if name in sys.modules else importlib.util.find_spec(name)
        origin = found.origin if found is not None else None  # None: a namespace package, or nothing
        if not own.is_file() or (origin is not None and Path(origin).resolve() == own):
            continue
        if origin is not None:
            raise ImportError(f"{Path(origin).parent}: a Python package named {name} comes before simuun's own "
                              f"({own.parent}) on the import path; rename it or work from another folder")
        spec = importlib.util.spec_from_file_location(name, own)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]  # as the import system does: no half-imported package stays
            raise


_own_packages()

from .centering import Centering
from .crawlers import Crawler
from .groups import Group, Placed
from .metrics import SwimmingMetrics, centering_metrics, cpg_metrics, member_summaries, summary, swimming_metrics
from .roles import Roles
from .runs import Metrics, Run
from .studies import read_table, sweep
from .swimmers import SWIM_SETTINGS, CpgSwimmer, Swimmer
from .systems import SystemFile

__all__ = ["__version__", "SWIM_SETTINGS", "Centering", "CpgSwimmer", "Crawler", "Group", "Metrics", "Placed", "Roles", "Run",
           "Swimmer", "SwimmingMetrics", "SystemFile", "centering_metrics", "cpg_metrics", "member_summaries",
           "read_table", "summary", "sweep", "swimming_metrics"]
