"""The report's studies (sections 4 and 6), each run through :mod:`simuun.sweeps` into a
table (``DIR/NAME.csv``) and drawn in the report's form (``DIR/NAME.png``):

- ``fig10``: U and |U/V| against the joint amplitude A for the smooth and the rough body
  at five frequencies, and U/f against f (the linear law);
- ``fig11``: U against lambda_N/lambda_T, both lambdas varied at several absolute values
  per ratio, at A = 35 and 70 degrees, f = 1 Hz;
- ``fig12``: turning paths (psi = 12 deg) of the smooth and the rough body, every link's
  mean path;
- ``fig18``: the 20-link eel of section 6 swimming forward and backward, against
  D'Aout & Aerts (1999, J. Exp. Biol. 202, 1511-1521).

Each function takes the output folder and the sweep's options and returns the sweep's
:class:`~simuun.sweeps.SweepOutcome` and a few lines saying what the study found.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from fmpy.util import read_csv

from .figures import _save
from .metrics import (body_points, lateral_amplitudes, link_positions, mean_paths, path_offset, roles_of,
                      swimming_metrics)
from .sweeps import SweepOutcome, in_case_order, prepare, run_sweep
from .swimmers import EEL_AMPLITUDE, Swimmer

SMOOTH = {"lambda-t": "1", "lambda-n": "10"}
ROUGH = {"lambda-t": "10", "lambda-n": "1"}
BODIES = {"smooth": SMOOTH, "rough": ROUGH}
# Fig. 10: nine amplitudes, the report's optimum of the smooth body (about 45 deg) among them
FIG10_AMPLITUDES = "10,20,30,40,45,50,60,70,80"
FIG10_FREQUENCIES = (0.5, 1.0, 1.5, 2.0, 2.5)
# Fig. 11: ratios lambda_N/lambda_T, and the geometric means sqrt(lambda_N lambda_T) at
# which each is run (the report's bodies have sqrt(10)); lambda_N above about 40 kg/m makes
# the explicit coupling at 0.01 s unstable on this 0.1 kg-per-link body
FIG11_RATIOS = (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50)
FIG11_LEVELS = (1.0, math.sqrt(10), 4.0)
# Section 6: the eel, forward and backward, as `simuun swim --preset` gives it (Swimmer.eel)
EEL_PRESETS = {"forward": "eel", "backward": "eel-backward"}
EEL = Swimmer.eel()
EEL_LENGTH, EEL_LINKS = EEL.n_links * EEL.link_length, EEL.n_links
# The figures that draw paths and body contours over a wave period sample it this often:
# the results have a row per communication step, and simuun swim's own step (the body
# carrying its drag) gives 6 per period, too few for a period's mean path
ROWS_PER_PERIOD = 40


def _study(name: str, out: Path, study: str, vary=None, cases=None, fixed=None, *, stop_time=None, workers=None,
           client=None, resume=False, progress=False, results=None, fmu_dir=None):
    """Run one study's sweep into ``out/NAME.csv``: its outcome, its table in case order,
    the study and its cases."""
    fixed = {**(fixed or {}), "stop-time": stop_time or 15, **({"fmu-dir": fmu_dir} if fmu_dir else {})}
    target, all_cases = prepare(study, vary, cases, fixed)
    table = Path(out) / f"{name}.csv"
    outcome = run_sweep(target, all_cases, table, workers=workers, client=client, resume=resume,
                        overwrite=not resume, results=results, progress=progress)
    return outcome, in_case_order(table, all_cases), target, all_cases


def _figure(cols: int, size: tuple[float, float]):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, cols, figsize=size, dpi=110, squeeze=False)
    return plt, fig, axes[0]


def fig10_cases() -> list[dict[str, str]]:
    """The bodies and frequencies of Fig. 10, each case at ``simuun swim``'s own step
    (:meth:`~simuun.swimmers.Swimmer.settings`): the drag coupling's gain held at the
    default swimmer's, so the step scales as 1 / (f A) and U/f stays invariant, and the rough
    body at 80 deg and 2.5 Hz is as stable as the default swimmer."""
    return [{**body, "frequency": repr(f)} for body in BODIES.values() for f in FIG10_FREQUENCIES]


def fig10(out: Path, **options) -> tuple[SweepOutcome, list[str]]:
    """Fig. 10: U and |U/V| against A, smooth and rough body, f = 0.5 ... 2.5 Hz (section 4)."""
    outcome, t, *_ = _study("fig10", out, "swim", {"amplitude": FIG10_AMPLITUDES}, fig10_cases(), **options)
    ok = t["status"] == "ok"
    freqs = np.unique(t["frequency"][ok]) if ok.any() else []
    plt, fig, (ax_u, ax_e, ax_f) = _figure(3, (15, 4.6))
    colours = plt.cm.plasma(np.linspace(0, 0.85, max(len(freqs), 1)))
    for body, style in (("smooth", "o-"), ("rough", "s--")):
        mine = ok & (t["lambda-t"] == float(BODIES[body]["lambda-t"]))
        for f, c in zip(freqs, colours):
            row = mine & (t["frequency"] == f)
            ax_u.plot(t["amplitude"][row], t["U"][row], style, color=c, ms=3.5, lw=1,
                      label=f"{body}, f = {f:g} Hz")
            ax_e.plot(t["amplitude"][row], t["efficiency"][row], style, color=c, ms=3.5, lw=1,
                      label=f"{body} body" if f == freqs[0] else None)
        for a, c in zip((30, 45, 70), ("tab:blue", "tab:green", "tab:red")):
            row = mine & (t["amplitude"] == a)
            ax_f.plot(t["frequency"][row], t["U"][row] / t["frequency"][row], style, color=c, ms=4, lw=1,
                      label=f"{body}, A = {a} deg")
    ax_u.axhline(0, color="0.5", lw=0.6)
    ax_f.axhline(0, color="0.5", lw=0.6)
    ax_u.set(xlabel="joint amplitude A (deg)", ylabel="U (m/s)",
             title="(a) velocity; > 0: against the wave (smooth), < 0: with it (rough)")
    ax_e.set(xlabel="joint amplitude A (deg)", ylabel="|U/V|", title="(b) propeller efficiency (all f overlap)")
    ax_f.set(xlabel="f (Hz)", ylabel="U/f (m per cycle)", title="(c) U/f against f: flat, U grows linearly with f")
    ax_u.legend(fontsize=6, ncol=2)
    ax_e.legend(fontsize=7)
    ax_f.legend(fontsize=7)
    for ax in (ax_u, ax_e, ax_f):
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 10: 7-link swimmer, explicit gait (eq. 3), phi_lag = 360/7 deg; "
                 "smooth: lambda_T = 1, lambda_N = 10; rough: 10, 1 (kg/m)", fontsize=10)
    _save(fig, Path(out) / "fig10.png", plt)
    lines = []
    for body in BODIES:
        mine = ok & (t["lambda-t"] == float(BODIES[body]["lambda-t"])) & (t["frequency"] == 1.0)
        if mine.any():
            best = np.argmax(np.abs(t["U"][mine]))
            lines.append(f"{body}, f = 1 Hz: largest |U| {t['U'][mine][best]:+.4f} m/s at A = "
                         f"{t['amplitude'][mine][best]:g} deg, |U/V| {t['efficiency'][mine][best]:.3f}")
        mine = ok & (t["lambda-t"] == float(BODIES[body]["lambda-t"]))
        if mine.any():
            per_cycle, amplitude = t["U"][mine] / t["frequency"][mine], t["amplitude"][mine]
            spread = max(np.ptp(per_cycle[amplitude == a]) / np.abs(per_cycle[amplitude == a]).mean()
                         for a in np.unique(amplitude))
            lines.append(f"{body}: U/f varies by at most {100 * spread:.2f} % across f = 0.5-2.5 Hz at one A")
    return outcome, lines + [f"table {Path(out) / 'fig10.csv'}, figure {Path(out) / 'fig10.png'}"]


def fig11_cases() -> list[dict[str, str]]:
    """The drag pairs of Fig. 11: every ratio at every level (lambda_N lambda_T = level^2)."""
    return [{"lambda-t": f"{g / math.sqrt(r):.6g}", "lambda-n": f"{g * math.sqrt(r):.6g}"}
            for r in FIG11_RATIOS for g in FIG11_LEVELS]


def fig11(out: Path, **options) -> tuple[SweepOutcome, list[str]]:
    """Fig. 11: U against lambda_N/lambda_T at A = 35 and 70 deg, f = 1 Hz (section 4)."""
    outcome, t, *_ = _study("fig11", out, "swim", {"amplitude": "35,70"}, fig11_cases(), {"frequency": 1}, **options)
    ok = t["status"] == "ok"
    ratio = t["lambda-n"] / t["lambda-t"]
    level = np.sqrt(t["lambda-n"] * t["lambda-t"])
    plt, fig, (ax,) = _figure(1, (8, 5))
    lines = []
    for a, colour in ((35, "tab:blue"), (70, "tab:red")):
        for g, marker in zip(FIG11_LEVELS, ("o", "s", "^")):
            row = ok & (t["amplitude"] == a) & np.isclose(level, g, rtol=1e-3)
            order = np.argsort(ratio[row])
            ax.plot(ratio[row][order], t["U"][row][order], marker + "-", color=colour, ms=4, lw=0.8,
                    alpha=0.5 + 0.5 * (g == FIG11_LEVELS[1]),
                    label=f"A = {a} deg, sqrt(lambda_N lambda_T) = {g:.3g} kg/m")
        row = ok & (t["amplitude"] == a)
        if row.any():
            ax.plot(np.sort(ratio[row]), np.abs(t["V"][row][np.argsort(ratio[row])]), "--", color=colour, lw=1,
                    label=f"|V|, A = {a} deg")
            # how far U depends on the ratio alone: its range across the absolute values at
            # each ratio, against the largest |U| at this amplitude
            spread = max((np.ptp(t["U"][row & np.isclose(ratio, r, rtol=1e-3)]), r) for r in FIG11_RATIOS
                         if (row & np.isclose(ratio, r, rtol=1e-3)).sum() > 1)
            largest = np.abs(t["U"][row]).max()
            lines.append(f"A = {a} deg: at one ratio, U differs across sqrt(lambda_N lambda_T) = "
                         f"{', '.join(f'{g:.3g}' for g in FIG11_LEVELS)} kg/m by up to {spread[0]:.4f} m/s "
                         f"({100 * spread[0] / largest:.1f} % of the largest |U|, {largest:.3f} m/s; "
                         f"at lambda_N/lambda_T = {spread[1]:g})")
    ax.axhline(0, color="0.5", lw=0.6)
    ax.set_xscale("log")
    ax.set(xlabel="lambda_N / lambda_T", ylabel="U (m/s)",
           title="Fig. 11: U against the drag ratio (7 links, f = 1 Hz); dashed: |V|")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left")
    _save(fig, Path(out) / "fig11.png", plt)
    return outcome, lines + [f"table {Path(out) / 'fig11.csv'}, figure {Path(out) / 'fig11.png'}"]


def _results(out: Path, name: str, study: str, cases, fixed, **options):
    """Run a study keeping every case's results (``out/NAME_results/``); the outcome, the
    table, and per case its results and system (set up again here, for its roles)."""
    folder = Path(out) / f"{name}_results"
    outcome, table, target, all_cases = _study(name, out, study, None, cases, fixed, results=folder, **options)
    runs = []
    with tempfile.TemporaryDirectory(prefix="simuun_experiment_") as workdir:
        for case, row in zip(all_cases, table):
            system = target.setup(case, Path(workdir))[0] if row["status"] == "ok" else None
            runs.append((read_csv(folder / row["results"]) if system is not None else None, system))
    return outcome, table, runs


def fig12(out: Path, **options) -> tuple[SweepOutcome, list[str]]:
    """Fig. 12: turning paths, A = 30 deg, phi_lag = 51.4 deg, psi = 12 deg, f = 1 Hz."""
    fixed = {"amplitude": 30, "phase-lag": 51.4, "offset": 12, "frequency": 1, "step": 1 / ROWS_PER_PERIOD}
    outcome, table, runs = _results(out, "fig12", "swim", list(BODIES.values()), fixed, **options)
    plt, fig, axes = _figure(2, (13, 6))
    lines = []
    for ax, body, row, (result, system) in zip(axes, BODIES, table, runs):
        if result is None:
            ax.set_title(f"{body} body: the case failed ({row['error']})", fontsize=8)
            continue
        roles = roles_of(system)
        x, y = link_positions(result, roles)
        xm, ym = mean_paths(result["time"], x, y, 1.0)
        n = x.shape[1]
        colours = plt.cm.viridis(np.linspace(0, 1, n))
        for i in range(n):
            ax.plot(x[:, i], y[:, i], lw=0.4, color=colours[i], alpha=0.6)
            ax.plot(xm[:, i], ym[:, i], lw=1.8, color=colours[i], label=f"link {i + 1} mean path"
                    if i in (0, n // 2, n - 1) else None)
        middle = n // 2
        tail = path_offset(xm, ym, n - 1, middle)
        head = path_offset(xm, ym, 0, middle)
        ax.plot(x[0, :], y[0, :], "-o", color="0.2", ms=2.5, lw=1)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set(xlabel="x (m)", ylabel="y (m)",
               title=f"({'ab'[body == 'rough']}) {body} body: heading rate {math.degrees(row['heading_rate']):+.1f} deg/s;"
                     f"\nmean path offset from the middle link's: tail {1000 * tail:.1f} mm, head {1000 * head:.1f} mm")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        lines.append(f"{body}: heading rate {math.degrees(row['heading_rate']):+.2f} deg/s, U {row['U']:+.4f} m/s; "
                     f"mean path of the tail link {1000 * tail:.1f} mm and of the head link {1000 * head:.1f} mm "
                     "from the middle link's")
    fig.suptitle("Fig. 12: turning, 7 links, A = 30 deg, phi_lag = 51.4 deg, psi = 12 deg, f = 1 Hz; "
                 "thin: link centres, thick: their mean paths over one period", fontsize=10)
    _save(fig, Path(out) / "fig12.png", plt)
    return outcome, lines + [f"table {Path(out) / 'fig12.csv'}, figure {Path(out) / 'fig12.png'}"]


def fig18(out: Path, **options) -> tuple[SweepOutcome, list[str]]:
    """Fig. 18: the eel of section 6 forward (wave head to tail, amplitude growing to the
    tail) and backward (wave tail to head, uniform amplitude): body contours over a cycle,
    lateral amplitude along the body, speed, against D'Aout & Aerts (1999)."""
    cases = [{"preset": preset} for preset in EEL_PRESETS.values()]
    outcome, table, runs = _results(out, "fig18", "swim", cases, {"step": 1 / (ROWS_PER_PERIOD * EEL.frequency)},
                                    **options)
    plt, fig, _ = _figure(1, (15, 6.5))
    fig.clf()
    grid = fig.add_gridspec(2, 2, width_ratios=(1, 1.6))
    ax_a, ax_f, ax_b = fig.add_subplot(grid[:, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
    s = np.arange(EEL_LINKS + 1) / EEL_LINKS
    lines = []
    f = EEL.frequency
    for name, row, (result, system), style, ax_c in zip(EEL_PRESETS, table, runs, ("-", "--"), (ax_f, ax_b)):
        if result is None:
            ax_c.set_title(f"{name}: the case failed ({row['error']})", fontsize=8)
            continue
        m = swimming_metrics(result, system)
        points = body_points(result, system)
        amplitude = lateral_amplitudes(result["time"], points, m.window) / EEL_LENGTH
        ax_a.plot(s, amplitude, "k" + style, marker="o", ms=3, label=f"simulated, {name}")
        # contours over the last period, in the frame of the swimming direction
        t = result["time"]
        w = (t >= m.window[1] - 1 / f - 1e-9)
        centre = points[w].mean(axis=1)
        direction = (centre[-1] - centre[0]) / np.hypot(*(centre[-1] - centre[0]))
        normal = np.array([-direction[1], direction[0]])
        origin = centre[0]
        head_first = float((points[w][-1, 0] - centre[-1]) @ direction) > 0
        for k, p in enumerate(points[w][:: max(1, int(w.sum() / 8))]):
            along, across = (p - origin) @ direction, (p - origin) @ normal
            ax_c.plot(along / EEL_LENGTH, across / EEL_LENGTH, "-", color=plt.cm.viridis(k / 8), lw=1.2)
            ax_c.plot(along[0] / EEL_LENGTH, across[0] / EEL_LENGTH, "o", color="crimson", ms=3)
        ax_c.set_aspect("equal")
        ax_c.set_ylim(-0.15, 0.15)
        ax_c.set(xlabel="along the swimming direction (L)", ylabel="lateral (L)",
                 title=f"{name}, {'head' if head_first else 'tail'} first: body every 1/8 cycle (red: head)\n"
                       f"U = {row['U'] / EEL_LENGTH:.2f} L/s, {row['U'] / (f * EEL_LENGTH):.2f} L per cycle, "
                       f"|U/V| = {row['efficiency']:.2f}")
        ax_c.grid(alpha=0.3)
        head_yaw = 0.5 * np.degrees(np.ptp(np.unwrap(result[f"{roles_of(system).body}.link[1].theta"][w])))
        lines.append(f"{name} ({'head' if head_first else 'tail'} first): U = {row['U']:.4f} m/s = "
                     f"{row['U'] / EEL_LENGTH:.3f} L/s, stride {row['U'] / (f * EEL_LENGTH):.3f} L per cycle, "
                     f"|U/V| = {row['efficiency']:.3f}; lateral amplitude head {amplitude[0]:.3f} L, "
                     f"middle {amplitude[EEL_LINKS // 2]:.3f} L, tail tip {amplitude[-1]:.3f} L; "
                     f"head yaw +/-{head_yaw:.1f} deg")
    ax_a.plot([1.0], [EEL_AMPLITUDE], "*", color="tab:orange", ms=12,
              label="D'Aout & Aerts 1999: forward, tail tip ~0.15 L (head yaw minimal)")
    ax_a.axhline(EEL_AMPLITUDE, color="tab:orange", ls=":", lw=1.5,
                 label="D'Aout & Aerts 1999: backward, about uniform ~0.15 L")
    ax_a.set(xlabel="position along the body (head 0, tail 1)", ylabel="lateral amplitude, left to right (L)",
             title="amplitude profile")
    ax_a.set_ylim(bottom=0)
    ax_a.grid(alpha=0.3)
    ax_a.legend(fontsize=7)
    fig.suptitle("Fig. 18: eel (20 links, L = 0.22 m, M = 13 g, lambda_N = 0.5, lambda_T = 0.01 kg/m), "
                 f"f = {f:g} Hz, |phi_lag| = {math.degrees(abs(EEL.phase_lag)):g} deg; joint amplitudes from D'Aout & "
                 "Aerts's envelopes",
                 fontsize=10)
    _save(fig, Path(out) / "fig18.png", plt)
    return outcome, lines + [f"table {Path(out) / 'fig18.csv'}, figure {Path(out) / 'fig18.png'}"]


EXPERIMENTS: dict[str, Callable[..., tuple[SweepOutcome, list[str]]]] = {
    "fig10": fig10, "fig11": fig11, "fig12": fig12, "fig18": fig18}
