"""The default CPG configuration: the report's set-up of section 3.2.2.

20 segmental oscillators; the motoneurons of every third one (segments 3, 6, ..., 18 for
the 6 joints of the 7-link body, ``"joint_segments": "even"``) drive the joints.

Sources of the numbers: this is simuun's own tuned network, built on the structure of
Ekeberg's lamprey network (Biol. Cybern. 69:363-374, 1993; reused by Ijspeert, Hallam &
Willshaw, Adapt. Behav. 7:151-172, 1999), with values that were not read from those
papers' tables:

* neuron constants (Theta, Gamma, tau_D, mu, tau_A of the E, C, L and M neurons) and the
  intrasegmental weights listed in ``_INTRASEGMENTAL``: E excites its own side's E, C, L
  and M, C inhibits the other side's E, C, L and M, L inhibits its own side's C. The L
  and M neurons have no adaptation (mu = 0), so their tau_A has no effect.
* intersegmental coupling and tonic weights, tuned so that the chain of 20 oscillates
  for tonic drives from about 0.3 to 3 with one wave per ~15 segments: every synapse is
  repeated, at 0.3 of its weight, over its source's segment and the 2 segments above it
  (towards the head). That repetition includes the source's own segment, so each weight
  the built network has within a segment is 1.3 times the listed one (E->L 16.9, crossed
  C->E -2.6). These ascending projections make the head segments lead, so the wave
  travels from head to tail (swapping ``up`` and ``down`` reverses it). The tonic weights
  (ratio E:C:L:M = 2:7:5:5) place the report's nominal drive I = 1 (eq. 4) at about 3.3 Hz.

Write it out as a file to edit and pass to ``simuun swim --cpg-config``::

    python -m fmus.cpg.lamprey > my_cpg.json
"""

from __future__ import annotations

import json
from typing import Any

_NEURONS = {
    "E": {"theta": -0.2, "gamma": 1.8, "tau_d": 0.03, "mu": 0.3, "tau_a": 0.4},
    "C": {"theta": 0.5, "gamma": 1.0, "tau_d": 0.02, "mu": 0.3, "tau_a": 0.2},
    "L": {"theta": 8.0, "gamma": 0.5, "tau_d": 0.05, "mu": 0.0, "tau_a": 1.0},
    "M": {"theta": 0.1, "gamma": 0.5, "tau_d": 0.02, "mu": 0.0, "tau_a": 1.0},
}
# (from, to, side, weight) within a segment
_INTRASEGMENTAL = [
    ("E", "E", "same", 0.4),
    ("E", "C", "same", 3.0),
    ("E", "L", "same", 13.0),
    ("E", "M", "same", 1.0),
    ("C", "E", "opposite", -2.0),
    ("C", "C", "opposite", -2.0),
    ("C", "L", "opposite", -1.0),
    ("C", "M", "opposite", -2.0),
    ("L", "C", "same", -1.0),
]
_ASCENDING = {"fraction": 0.3, "up": 2}


def _connections() -> list[dict[str, Any]]:
    local = [{"from": a, "to": b, "side": side, "weight": w, "up": 0, "down": 0} for a, b, side, w in _INTRASEGMENTAL]
    ascending = [
        {
            "from": a,
            "to": b,
            "side": side,
            "weight": round(_ASCENDING["fraction"] * w, 6),
            "up": _ASCENDING["up"],
            "down": 0,
        }
        for a, b, side, w in _INTRASEGMENTAL
    ]
    return local + ascending


DEFAULT_CONFIG: dict[str, Any] = {
    "segments": 20,
    "neurons": _NEURONS,
    "tonic": {"E": 0.4, "C": 1.4, "L": 1.0, "M": 1.0},
    "connections": _connections(),
    "joint_segments": "even",
}


if __name__ == "__main__":
    print(json.dumps(DEFAULT_CONFIG, indent=2))
