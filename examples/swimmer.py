"""The default swimmer built by hand with the Python API: three FMUs, wired like Fig. 4
(``simuun swim --coupling separate``; by default the body carries its drag itself).

    ./venv-run python examples/swimmer.py
"""

from pathlib import Path

from orchestrator import System, simulate, write_results
from simuun import Swimmer
from simuun.build import build_swimmer_fmus
from simuun.metrics import swimming_metrics
from simuun.roles import Roles

fmus = build_swimmer_fmus(7, Path("results/fmus"))          # body chain, drag model, gait

system = System("swimmer")
system.add_component("gait", fmus["gait"])
system.add_component("body", fmus["body_chain"])
system.add_component("drag", fmus["drag_model"])
for q in ("angle", "rate", "acceleration"):                  # eq. 3 drives the joints
    system.connect(f"gait.joint[*].{q}", f"body.joint[*].{q}_ref")
for q in ("theta", "vx", "vy", "omega"):                     # link motion into eq. 1
    system.connect(f"body.link[*].{q}", f"drag.link[*].{q}")
for q in ("fx", "fy", "torque"):                             # drag back onto the links
    system.connect(f"drag.link[*].{q}", f"body.link[*].{q}")
system.set("drag.lambda_t", 1.0)                             # smooth body
system.set("drag.lambda_n", 10.0)
Roles(body="body", links=7, gait="gait").record(system)      # what the metrics look at

# simuun swim --coupling separate's master settings; the result is a numpy structured array
result = simulate(system, Swimmer(coupling="separate").settings())
write_results(result, "results/swimmer_api.csv")
m = swimming_metrics(result, system)
print(f"U = {m.U:.4f} m/s, V = {m.V:.4f} m/s, |U/V| = {m.efficiency:.4f}")
