"""simuun: the SIMUUN report's systems, built from the ``fmus`` FMUs and co-simulated by
the ``orchestrator``.

- :mod:`simuun.swimmers`: the explicit-gait and neural-control swimmers (sections 3-4, 6);
- :mod:`simuun.centering`: the centering behaviour between walls (section 5);
- :mod:`simuun.roles`: which component plays which part, recorded with a system;
- :mod:`simuun.metrics`: U, V, |U/V|, heading rate, the CPG's rhythm, the passage;
- :mod:`simuun.calibration`: set-up steps that must be simulated (cached);
- :mod:`simuun.figures`: trajectories, animation, Figs. 15-17;
- :mod:`simuun.monolithic`: the same swimmer as one ODE, the reference;
- :mod:`simuun.sweeps`: parameter sweeps, run by ``simuun.sweep(...)``;
- :mod:`simuun.experiments`: the report's studies, Figs. 10, 11, 12 and 18;
- :mod:`simuun.build`: builds the FMUs; :mod:`simuun.cli`: the ``simuun`` command.
"""

from .centering import Centering
from .metrics import SwimmingMetrics, centering_metrics, cpg_metrics, summary, swimming_metrics
from .roles import Roles
from .swimmers import SWIM_SETTINGS, CpgSwimmer, Swimmer
from .sweeps import read_table, sweep

__all__ = ["SWIM_SETTINGS", "Centering", "CpgSwimmer", "Roles", "Swimmer", "SwimmingMetrics",
           "centering_metrics", "cpg_metrics", "read_table", "summary", "sweep", "swimming_metrics"]
