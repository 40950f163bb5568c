"""The default swimmer wired by hand with the engine: three FMUs connected like the
Simulink diagram of Fig. 4 (what ``simuun.Swimmer(coupling="separate")`` builds; by default
the body carries its drag itself), co-simulated by :func:`orchestrator.simulate`.

    ./venv-run python examples/wiring_by_hand.py

Writes ``results/wiring_by_hand.csv`` and prints the same U as
``simuun swim --coupling separate --json``.
"""

import os

from orchestrator import System, simulate, write_results
from simuun import Roles, Swimmer, swimming_metrics
from simuun.build import build_swimmer_fmus, default_fmu_dir

stop_time = float(os.environ.get("SIMUUN_EXAMPLE_STOP_TIME", 15))  # s; the tests shorten it
fmus = build_swimmer_fmus(7, default_fmu_dir())  # body chain, drag model, gait

system = System("swimmer")
system.add_component("gait", fmus["gait"])
system.add_component("body", fmus["body_chain"])
system.add_component("drag", fmus["drag_model"])
for q in ("angle", "rate", "acceleration"):  # eq. 3 drives the joints
    system.connect(f"gait.joint[*].{q}", f"body.joint[*].{q}_ref")
for q in ("theta", "vx", "vy", "omega"):  # link motion into eq. 1
    system.connect(f"body.link[*].{q}", f"drag.link[*].{q}")
for q in ("fx", "fy", "torque"):  # drag back onto the links
    system.connect(f"drag.link[*].{q}", f"body.link[*].{q}")
system.set("drag.lambda_t", 1.0)  # smooth body
system.set("drag.lambda_n", 10.0)
Roles(body="body", links=7, gait="gait").record(system)  # what the metrics look at

# the separate coupling's master settings (the drag forces predicted over a step);
# the result is a numpy structured array, a column per output
settings = Swimmer(coupling="separate").run_settings(stop_time)
result = simulate(system, settings)
write_results(result, "results/wiring_by_hand.csv")
m = swimming_metrics(result, system)
print(f"U = {m.U:.4f} m/s, V = {m.V:.4f} m/s, |U/V| = {m.efficiency:.4f}")
