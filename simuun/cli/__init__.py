"""The ``simuun`` command line, a thin face over the library: each command turns its
options into a model object (:mod:`simuun.cli.options`) and calls the library
(:mod:`simuun.cli.commands`). Only this package reads argument vectors: the library never does.

    simuun swim [--amplitude 30 ...]           Swimmer / CpgSwimmer: run, CSV, plot, figures
    simuun crawl [--mu-n 0.4 ...]              Crawler
    simuun centering [--walls maze ...]        Centering: the passage figures too
    simuun run SYSTEM.ssp [--set c.v=x ...]    SystemFile: any SSP/SSD system
    simuun sweep swim --vary amplitude=10:80:10 --out table.csv    simuun.studies.run_sweep
    simuun experiment fig10 --out docs/        simuun.experiments
    simuun build | graph | info | plot         FMUs, wiring, variables, result columns
"""

from .commands import main

__all__ = ["main"]
