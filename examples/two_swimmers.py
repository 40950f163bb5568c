"""Two bodies in one system: a smooth swimmer travelling (eq. 3) and a rough one rotating
in place beside it, each with its own body, drag and gait, written as one .ssp.

    ./venv-run python examples/two_swimmers.py

The components are named after each body (eel1_body, eel2_gait, ...), each body keeps its
roles under its name, and the figures come per body. Run the .ssp again with
``simuun run results/two_swimmers.ssp --json``.
"""

import math
from dataclasses import replace
from pathlib import Path

from orchestrator import simulate, write_results
from orchestrator.ssp import write_ssp
from simuun import Group, Placed, Swimmer, member_summaries

group = Group({
    "eel1": Placed(Swimmer()),                                            # smooth, at the origin
    "eel2": Placed(Swimmer(law="rotation", lambda_t=10.0, lambda_n=1.0),  # rough, 1 m to the left
                   x=0.0, y=1.0, heading=math.radians(90)),
}, name="two_swimmers")
system = group.system(Path("results/fmus"))          # builds (or reuses) the FMUs there
settings = replace(group.settings(), stop_time=6.0)

result = simulate(system, settings)
write_results(result, "results/two_swimmers.csv")
write_ssp(system, "results/two_swimmers.ssp", settings)
for body, figures in member_summaries(result, system).items():
    print(body, ", ".join(f"{name} = {value:+.4g}" for name, value in figures.items()))
print("components:", ", ".join(system.components))
print("system written to results/two_swimmers.ssp; run it again with: simuun run results/two_swimmers.ssp --json")
