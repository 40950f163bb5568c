"""The units our FMUs' Real variables are declared in, as FMI 2.0 ``<UnitDefinitions>``.

Each unit is named as Modelica and FMI tools write it (``N.m``, ``rad/s2``) and defined by
its exponents of the SI base units (and ``rad``, which FMI 2.0 counts as a base unit of its
own), so a tool that reads the model description can label plots, check connections and
convert. Dimensionless quantities (neural activity, tonic drives, flags, factors) are
``1``.
"""

from __future__ import annotations

# unit -> exponents of FMI 2.0's base units (kg, m, s, A, K, mol, cd, rad)
UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "rad.m": {"rad": 1, "m": 1},
    "1/m": {"m": -1},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "kg": {"kg": 1},
    "kg/m": {"kg": 1, "m": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "J": {"kg": 1, "m": 2, "s": -2},
    "kg.m2/s": {"kg": 1, "m": 2, "s": -1},
    "N/m": {"kg": 1, "s": -2},
}

# the planar link quantities the body, the environment and the sensors exchange
LINK_UNITS = {
    "x": "m",
    "y": "m",
    "theta": "rad",
    "vx": "m/s",
    "vy": "m/s",
    "omega": "rad/s",
    "fx": "N",
    "fy": "N",
    "torque": "N.m",
}
