"""simuun: the SIMUUN report's systems, built from the ``fmus`` FMUs and co-simulated by
the ``orchestrator``."""
