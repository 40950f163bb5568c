"""Pedundulatory swimming (report 2.1, 3.1, Fig. 3-f): the rough, polychaete-like body with
a pair of parapodia on every link, U against the stroke's phase phi_p.

Runs the swimmer through its FMUs for each phi_p (0 to 180 degrees; phi_p + 180 is the
mirror image of phi_p), and for the body without appendages and with them held still,
prints the table and draws ``results/polychaete_phase.png``. About 15 s of wall time.

    ./venv-run python examples/polychaete.py
"""

import math
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from orchestrator import simulate  # noqa: E402
from simuun.metrics import swimming_metrics  # noqa: E402
from simuun.swimmers import Swimmer  # noqa: E402

OUT = Path("results")
FMUS = OUT / "fmus"
ROUGH = Swimmer(lambda_t=10.0, lambda_n=1.0)
WITH_PARAPODIA = replace(ROUGH, parapodia=tuple(range(1, ROUGH.n_links + 1)))
PHASES = np.arange(0.0, 180.1, 22.5)   # degrees


def speed(swimmer: Swimmer) -> float:
    """U (m/s) of a 15 s run at simuun swim's settings."""
    system = swimmer.system(FMUS)
    return swimming_metrics(simulate(system, swimmer.settings()), system).U


def main() -> None:
    OUT.mkdir(exist_ok=True)
    plain, held = speed(ROUGH), speed(replace(WITH_PARAPODIA, stroke_amplitude=0.0))
    stroking = [speed(replace(WITH_PARAPODIA, stroke_phase=math.radians(p))) for p in PHASES]
    print(f"no parapodia:            U = {plain:+.5f} m/s")
    print(f"parapodia held still:    U = {held:+.5f} m/s")
    for phase, u in zip(PHASES, stroking):
        print(f"stroke at phi_p = {phase:5.1f}: U = {u:+.5f} m/s ({100 * (u / held - 1):+.1f} % against held)")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(PHASES, stroking, "o-", label="stroking, A_p = 30 deg")
    ax.axhline(held, color="tab:orange", ls="--", label="parapodia held still")
    ax.axhline(plain, color="0.4", ls=":", label="no parapodia")
    ax.set_xlabel("stroke phase phi_p (deg)")
    ax.set_ylabel("U (m/s; < 0: with the wave)")
    ax.set_title("Rough body (lambda_T 10, lambda_N 1), a pair on every link")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT / "polychaete_phase.png", dpi=120)
    print(f"figure: {OUT / 'polychaete_phase.png'}")


if __name__ == "__main__":
    main()
