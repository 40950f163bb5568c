"""simuun: the SIMUUN report's systems, built from the ``fmus`` FMUs and co-simulated by
the ``orchestrator``.

- :mod:`simuun.swimmers`: the explicit-gait and neural-control swimmers (sections 3-4, 6);
- :mod:`simuun.centering`: the centering behaviour between walls (section 5);
- :mod:`simuun.groups`: several bodies, each with its own environment and control, in one system;
- :mod:`simuun.roles`: which component plays which part, recorded with a system;
- :mod:`simuun.metrics`: U, V, |U/V|, heading rate, sideways drift, the CPG's rhythm, the passage;
- :mod:`simuun.calibration`: set-up steps that must be simulated (cached);
- :mod:`simuun.figures`: trajectories, animation, Figs. 15-17;
- :mod:`simuun.monolithic`: the same swimmer as one ODE, the reference;
- :mod:`simuun.sweeps`: parameter sweeps, run by ``simuun.sweep(...)``;
- :mod:`simuun.experiments`: the report's studies, Figs. 10, 11, 12 and 18;
- :mod:`simuun.build`: builds the FMUs; :mod:`simuun.cli`: the ``simuun`` command.
"""

from .centering import Centering
from .groups import Group, Placed
from .metrics import SwimmingMetrics, centering_metrics, cpg_metrics, member_summaries, summary, swimming_metrics
from .roles import Roles
from .swimmers import SWIM_SETTINGS, CpgSwimmer, Swimmer
from .sweeps import read_table, sweep

__all__ = ["SWIM_SETTINGS", "Centering", "CpgSwimmer", "Group", "Placed", "Roles", "Swimmer", "SwimmingMetrics",
           "centering_metrics", "cpg_metrics", "member_summaries", "read_table", "summary", "sweep",
           "swimming_metrics"]
