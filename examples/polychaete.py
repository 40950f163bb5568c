"""Pedundulatory locomotion (report 2.1, 2.2, 3.1, Fig. 3-f): the rough, polychaete-like
body with a pair of parapodia on every link, swimming and crawling, U against the
stroke's phase phi_p.

For each phi_p (0 to 180 degrees; phi_p + 180 is the mirror image of phi_p) the body swims
(:class:`simuun.Swimmer`, lambda_T = 10, lambda_N = 1 kg/m) and crawls
(:class:`simuun.Crawler`, the ground friction of 2.2), beside the body without appendages
and with them held still. Prints the tables and draws ``results/polychaete_phase.png``.

    ./venv-run python examples/polychaete.py
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import simuun

stop_time = float(os.environ.get("SIMUUN_EXAMPLE_STOP_TIME", 15))  # s; the tests shorten it
EVERY_LINK = tuple(range(1, 8))
BODIES = {
    "swimming": simuun.Swimmer(lambda_t=10.0, lambda_n=1.0, parapodia=EVERY_LINK),
    "crawling": simuun.Crawler(parapodia=EVERY_LINK),
}
PHASES = np.arange(0.0, 180.1, 45.0)  # degrees

if __name__ == "__main__":  # the sweeps' workers import this script anew
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (what, model) in zip(axes, BODIES.items()):
        plain = model.replace(parapodia=()).run(stop_time).metrics.U
        held = model.replace(stroke_amplitude=0.0).run(stop_time).metrics.U
        table = simuun.sweep(model, vary={"stroke_phase": np.radians(PHASES)}, stop_time=stop_time, workers=2)
        print(f"{what}: no parapodia U = {plain:+.5f} m/s, parapodia held still U = {held:+.5f} m/s")
        for phase, u in zip(PHASES, table["U"]):
            print(
                f"  stroke at phi_p = {phase:5.1f} deg: U = {u:+.5f} m/s ({100 * (u / held - 1):+.1f} % against held)"
            )
        ax.plot(PHASES, table["U"], "o-", label=f"stroking, A_p = {np.degrees(model.stroke_amplitude):g} deg")
        ax.axhline(held, color="tab:orange", ls="--", label="parapodia held still")
        ax.axhline(plain, color="0.4", ls=":", label="no parapodia")
        ax.set(
            xlabel="stroke phase phi_p (deg)",
            ylabel="U (m/s; < 0: with the wave)",
            title=f"{what}, a pair on every link",
        )
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    Path("results").mkdir(exist_ok=True)
    fig.savefig("results/polychaete_phase.png", dpi=120)
    print("wrote results/polychaete_phase.png")
