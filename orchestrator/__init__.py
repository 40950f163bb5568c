"""The co-simulation engine: systems of FMI 2.0 Co-Simulation FMUs, SSP files, results.

Knows only FMI and SSP: it runs any tool's FMUs through fmpy and never imports the
physics (``fmus``) or the application (``simuun``).
"""

from .errors import SimulationError, SimuunError
from .master import simulate
from .results import write_results
from .settings import MasterSettings
from .ssp import list_parameter_sets, read_ssv, read_system, write_ssd, write_ssp, write_ssv, write_ssv_for
from .system import Connection, System

__all__ = [
    "Connection",
    "MasterSettings",
    "SimulationError",
    "SimuunError",
    "System",
    "list_parameter_sets",
    "read_ssv",
    "read_system",
    "simulate",
    "write_results",
    "write_ssd",
    "write_ssp",
    "write_ssv",
    "write_ssv_for",
]
