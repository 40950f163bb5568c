"""Two bodies in one system: a smooth swimmer travelling (eq. 3) and a rough one rotating
in place beside it, each with its own body, drag and gait, written as one .ssp.

    ./venv-run python examples/two_swimmers.py

The components are named after each body (eel1_body, eel2_gait, ...), each body keeps its
roles under its name, and the figures come per body. Writes ``results/two_swimmers.csv``
and ``results/two_swimmers.ssp``; ``simuun run results/two_swimmers.ssp --json`` runs the
system again.
"""

import math
import os

import simuun

stop_time = float(os.environ.get("SIMUUN_EXAMPLE_STOP_TIME", 6))  # s; the tests shorten it

group = simuun.Group(
    {
        "eel1": simuun.Placed(simuun.Swimmer()),  # smooth, at the origin
        "eel2": simuun.Placed(
            simuun.Swimmer(law="rotation", lambda_t=10.0, lambda_n=1.0),  # rough, 1 m to the left
            x=0.0,
            y=1.0,
            heading=math.radians(90),
        ),
    },
    name="two_swimmers",
)
run = group.run(stop_time=stop_time)
for body, figures in run.metrics.bodies.items():
    print(body, ", ".join(f"{name} = {value:+.4g}" for name, value in figures.items()))
print("components:", ", ".join(run.system.components))
print("wrote", run.to_csv("results/two_swimmers.csv"), "and", run.to_ssp("results/two_swimmers.ssp"))
