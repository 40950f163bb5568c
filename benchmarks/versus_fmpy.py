"""Work-precision: fmpy's SSP runner against ours, on the same .ssp file.

For the default 7-link swimmer and the 20-link eel of section 6 (15 s simulated), each
run's error in U against a tight monolithic integration of the same equations, and its
wall time:

- fmpy's ``fmpy.ssp.simulation.simulate_ssp`` (a plain fixed-step Jacobi loop) at
  several communication steps;
- ours (``orchestrator.simulate``) at several steps and settings, among them the
  default ``simuun swim`` uses.

Prints the table and saves the work-precision plot (error against wall time).

    ./venv-run python benchmarks/versus_fmpy.py [--plot docs/work_precision.png] [--quick]
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet

from orchestrator.master import simulate
from orchestrator.settings import MasterSettings
from orchestrator.ssp import write_ssp
from simuun.metrics import swimming_metrics
from simuun.monolithic import reference_metrics
from simuun.swimmers import DRAG_FORCES, SWIM_SETTINGS, Swimmer

STOP = SWIM_SETTINGS.stop_time
OURS = [
    ("constant", dict(step=0.01)),
    ("constant", dict(step=0.005)),
    ("linear (default)", dict(step=0.01, extrapolation="linear", predict=DRAG_FORCES)),
    ("linear", dict(step=0.02, extrapolation="linear", predict=DRAG_FORCES)),
    ("linear", dict(step=0.005, extrapolation="linear", predict=DRAG_FORCES)),
    ("quadratic", dict(step=0.0125, extrapolation="quadratic", predict=DRAG_FORCES)),
    (
        "iterated, trapezoidal",
        dict(step=0.02, iterations=10, coupling_tolerance=1e-8, predict=DRAG_FORCES, extrapolation="linear"),
    ),
]
FMPY_STEPS = (0.01, 0.005, 0.0025, 0.00125)


def fmpy_parameters(system) -> ParameterSet:
    """fmpy's runner ignores an SSD's parameter bindings; it takes one set of full names."""
    parameters = []
    for name, comp in system.components.items():
        for var, value in comp.values.items():
            kind = comp.model.variables[var].type
            if kind != "String":  # fmpy's runner cannot set strings (ours are the defaults anyway)
                parameters.append(Parameter(name=f"{name}.{var}", type=kind, value=value))
    return ParameterSet(name="swimmer", parameters=parameters)


def error_of(result, system, u_ref: float) -> float:
    try:
        u = swimming_metrics(result, system).U
    except Exception:  # noqa: BLE001 - a diverged run has no U
        return math.nan
    return abs(u / u_ref - 1) if np.isfinite(u) else math.nan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", type=Path, default=Path("docs/work_precision.png"), help="where to save the plot")
    ap.add_argument("--quick", action="store_true", help="fewer fmpy steps (for a smoke run)")
    args = ap.parse_args()
    fmpy_steps = FMPY_STEPS[:2] if args.quick else FMPY_STEPS
    rows: dict[str, list[tuple[str, str, float, float]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        # the drag model beside the body: the system of three FMUs both runners take
        for case, swimmer in (
            ("7-link swimmer", Swimmer(coupling="separate")),
            ("20-link eel", Swimmer.eel("backward", coupling="separate")),
        ):
            system = swimmer.system(Path(tmp) / "fmus")
            ssp = write_ssp(system, Path(tmp) / f"{swimmer.n_links}.ssp", SWIM_SETTINGS.as_dict())
            u_ref = reference_metrics(swimmer, STOP, rtol=1e-10, atol=1e-12).U
            rows[case] = []
            for h in fmpy_steps:
                start = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    try:
                        result = simulate_ssp(
                            str(ssp), stop_time=STOP, step_size=h, parameter_set=fmpy_parameters(system)
                        )
                        err = error_of(result, system, u_ref)
                    except Exception:  # noqa: BLE001 - an unstable coupling can make the FMU fail
                        err = math.nan
                wall = time.perf_counter() - start
                rows[case].append(("fmpy simulate_ssp", f"step {h:g}", err, wall))
                print(f"{case:15s} fmpy  step {h:<8g} error {100 * err:8.4f}%  wall {wall:7.2f} s", flush=True)
            for label, options in OURS:
                settings = MasterSettings(stop_time=STOP, **options)
                start = time.perf_counter()
                try:
                    err = error_of(simulate(system, settings), system, u_ref)
                except Exception:  # noqa: BLE001
                    err = math.nan
                wall = time.perf_counter() - start
                rows[case].append(("simuun " + label, f"step {options['step']:g}", err, wall))
                print(
                    f"{case:15s} ours  {label:22s} step {options['step']:<7g} error {100 * err:8.4f}%  "
                    f"wall {wall:7.2f} s  ({STOP / wall:5.1f}x real time)",
                    flush=True,
                )
    print()
    print("| case | runner | setting | error in U | wall time (15 s simulated) | x real time |")
    print("|---|---|---|---|---|---|")
    for case, entries in rows.items():
        for runner, setting, err, wall in entries:
            shown = "diverged" if math.isnan(err) else f"{100 * err:.4f} %"
            print(f"| {case} | {runner} | {setting} | {shown} | {wall:.2f} s | {STOP / wall:.1f} |")
    plot(rows, args.plot)
    print(f"\nplot: {args.plot}")


def plot(rows, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(rows), figsize=(11, 5.2), dpi=120)
    for ax, (case, entries) in zip(np.atleast_1d(axes), rows.items()):
        fmpy = [(w, e) for r, _, e, w in entries if r.startswith("fmpy") and np.isfinite(e)]
        ours = [(w, e, r) for r, _, e, w in entries if r.startswith("simuun") and np.isfinite(e)]
        if fmpy:
            w, e = zip(*sorted(fmpy))
            ax.loglog(w, e, "s-", color="tab:red", label="fmpy simulate_ssp (steps 0.01 ... 0.00125 s)")
        for marker, key in (("o", "constant"), ("^", "linear"), ("v", "quadratic"), ("D", "iterated")):
            pts = sorted((w, e) for w, e, r in ours if key in r)
            if pts:
                ax.loglog(*zip(*pts), marker + "-", label=f"simuun, {key}")
        default = [(w, e) for w, e, r in ours if "default" in r]
        if default:
            ax.loglog(*default[0], "*", color="k", ms=14, label="simuun default")
        ax.axvline(STOP / 10, color="0.6", ls=":", label="10x faster than real time")
        ax.axhline(1e-3, color="0.6", ls="--", label="0.1 % error")
        ax.set_title(case)
        ax.set_xlabel("wall time (s) for 15 s simulated")
        ax.set_ylabel("relative error in U")
        ax.grid(alpha=0.3, which="both")
    handles, labels = np.atleast_1d(axes)[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


if __name__ == "__main__":
    main()
