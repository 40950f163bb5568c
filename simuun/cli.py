"""The ``simuun`` command line: a thin layer over the Python API.

    simuun build --links 7 --out fmus/         build the FMUs of every kind
    simuun swim [--amplitude 30 ...]           run the report's swimmer
    simuun run SYSTEM.ssp [--set c.v=x ...]    run any SSP/SSD system
    simuun graph SYSTEM.ssp --out wiring.png   draw a system's wiring
    simuun info FMU|SYSTEM [--json]            list the variables, components, connections
    simuun plot RESULT.csv VARIABLE...         draw result columns against time
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy.util import read_csv

from orchestrator.coupling import ACCELERATIONS, EXTRAPOLATIONS
from orchestrator.diagram import collapse_buses, draw_system
from orchestrator.errors import SimulationError, SimuunError
from orchestrator.exchange import pattern_regex
from orchestrator.master import SimulationInterrupted, simulate
from orchestrator.results import read_metadata, select_columns, write_metadata, write_results
from orchestrator.settings import ALGORITHMS, ON_DIVERGENCE, MasterSettings
from orchestrator.ssp import read_system, write_ssp
from orchestrator.system import System

from .build import ACTUATIONS, KINDS, BuildError, build_fmus
from .centering import Centering, layout_of
from .figures import animate_body, plot_columns, plot_control, plot_passage, plot_sensor_readings, plot_trajectories
from .info import describe, info
from .metrics import centering_metrics, columns_read, summary
from .roles import Roles
from .swimmers import SWIM_SETTINGS, CpgSwimmer, Swimmer


PRESETS = {"eel": "forward", "eel-backward": "backward"}   # --preset: the direction of Swimmer.eel


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "simuun" / "fmus"


def _integer(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    return value


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return value


def _add_run_options(p: argparse.ArgumentParser, defaults: MasterSettings | None) -> None:
    """Master options; unset ones come from ``defaults`` (swim) or the system file (run)."""
    def default(name: str) -> str:
        if defaults is None:
            return "default: the system's, else " + str(getattr(MasterSettings(), name))
        return f"default {getattr(defaults, name)}"

    g = p.add_argument_group("master algorithm")
    g.add_argument("--stop-time", type=_number, metavar="S", help=f"simulated time in seconds ({default('stop_time')})")
    g.add_argument("--step", type=_number, metavar="S",
                   help=f"communication step in seconds; the first one when adaptive ({default('step')})")
    g.add_argument("--algorithm", choices=ALGORITHMS, help=f"stepping order ({default('algorithm')})")
    g.add_argument("--extrapolation", choices=tuple(EXTRAPOLATIONS),
                   help=f"predicted inputs are held at the step mean of this extrapolation ({default('extrapolation')})")
    g.add_argument("--predict", metavar="PATTERNS",
                   help="space-separated component.variable patterns of the inputs that extrapolation, "
                        f"iteration and step control act on ({default('predict')})")
    g.add_argument("--iterations", type=_integer, metavar="N",
                   help=f"strong coupling: repeat each step up to N times until converged ({default('iterations')})")
    g.add_argument("--coupling-tolerance", type=_number, metavar="TOL",
                   help=f"relative convergence tolerance of the iteration ({default('coupling_tolerance')})")
    g.add_argument("--acceleration", choices=tuple(ACCELERATIONS),
                   help=f"fixed-point update of the iteration ({default('acceleration')})")
    g.add_argument("--on-divergence", choices=ON_DIVERGENCE,
                   help=f"when the iteration does not converge ({default('on_divergence')})")
    g.add_argument("--adaptive", action="store_const", const=True,
                   help="control the communication step from the coupling error, with rollback")
    g.add_argument("--tolerance", type=_number, metavar="TOL",
                   help=f"relative tolerance of the adaptive step control ({default('tolerance')})")
    g.add_argument("--min-step", type=_number, metavar="S", help=f"smallest adaptive step ({default('min_step')})")
    g.add_argument("--max-step", type=_number, metavar="S", help=f"largest adaptive step ({default('max_step')})")
    r = p.add_argument_group("results")
    r.add_argument("--output-interval", type=_number, metavar="S",
                   help="time between recorded rows, a multiple of the step (default: every step)")
    r.add_argument("--out", type=Path, default=None, metavar="CSV",
                   help="write every recorded output to this CSV (columns time, component.variable), and "
                        "their units and descriptions beside it (CSV.csv-metadata.json)")
    r.add_argument("--outputs", metavar="PATTERNS",
                   help="record only these space-separated component.variable patterns ([*]: any index, "
                        "*: anything), e.g. \"body.link[4].* body.com.*\" (default: every output)")
    r.add_argument("--json", action="store_true", help="print one JSON object with the summary")
    r.add_argument("--no-progress", action="store_true", help="do not draw a progress bar")


_MASTER_OPTIONS = ("stop_time", "step", "algorithm", "extrapolation", "predict", "iterations",
                   "coupling_tolerance", "acceleration", "on_divergence", "adaptive", "tolerance",
                   "min_step", "max_step", "output_interval")


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line, pointing at --help, instead of the whole usage text."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def parser() -> argparse.ArgumentParser:
    top = _Parser(
        prog="simuun",
        description="Undulatory locomotion as FMI 2.0 co-simulation (SIMUUN re-created).")
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    b = sub.add_parser("build", help="build the FMUs for a number of links",
                       description="Build FMI 2.0 Co-Simulation FMUs of every kind (or those chosen) for N "
                                   "links into a folder, for use in any FMI tool: the body chain (prescribed "
                                   "joint motion and joint torques), the fluid drag, the explicit gait, the "
                                   "neural CPG, the distance sensors and the centering controller. The "
                                   "number of links and the sensor pairs fix the variables; all else is a "
                                   "parameter ('simuun info FMU' lists them).")
    b.add_argument("--links", type=_integer, default=7, help="number of links (default 7)")
    b.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS), metavar="KIND",
                   help=f"which kinds to build (default all: {' '.join(KINDS)})")
    b.add_argument("--actuation", choices=(*ACTUATIONS, "both"), default="both",
                   help="joint actuation of the body chain FMU (default both)")
    b.add_argument("--sensors", nargs="+", type=_integer, default=[1, 1], metavar="LINK",
                   help="sensors and centering FMUs: the link carrying each distance-sensor pair, head = 1 "
                        "(default 1 1: the report's two pairs on the head)")
    b.add_argument("--out", type=Path, default=Path("fmus_built"), metavar="DIR",
                   help="folder for the FMUs (default ./fmus_built)")

    s = sub.add_parser("swim", help="run the report's swimmer (explicit gait or neural CPG)",
                       description="Co-simulate the N-link swimmer (report sections 3-4): gait, body "
                                   "and drag FMUs, or with --control cpg the neural CPG, a torque-driven "
                                   "body and drag FMUs. Prints U, V and |U/V|.")
    g = s.add_argument_group("swimmer (report sections 3.1, 3.2.1)")
    g.add_argument("--preset", choices=tuple(PRESETS),
                   help="the eel of section 6 swimming forward (head first, the amplitude growing towards the "
                        "tail) or backward (tail first, a uniform amplitude): 20 links, L = 0.22 m, M = 13 g, "
                        "lambda_N = 0.5, lambda_T = 0.01, f = 2 Hz; the options below given as well override it")
    # the body's defaults are Body's (None: not given, so that a preset's values stand)
    g.add_argument("--links", type=_integer, default=None, help="number of links N (default 7)")
    g.add_argument("--link-length", type=_number, default=None, metavar="M", help="link length in m (default 0.1)")
    g.add_argument("--link-mass", type=_number, default=None, metavar="KG", help="link mass in kg (default 0.1)")
    g.add_argument("--lambda-t", type=_number, default=None, metavar="KG/M",
                   help="tangential drag coefficient lambda_T (default 1: smooth body)")
    g.add_argument("--lambda-n", type=_number, default=None, metavar="KG/M",
                   help="normal drag coefficient lambda_N (default 10: smooth body)")
    g.add_argument("--distributed-drag", action="store_const", const=True, default=None,
                   help="integrate the drag along each link instead of at its centre")
    g.add_argument("--amplitude", type=_number, metavar="DEG",
                   help="explicit gait: joint amplitude A in degrees (default 30)")
    g.add_argument("--frequency", type=_number, metavar="HZ", help="explicit gait: wave frequency f (default 1)")
    g.add_argument("--phase-lag", type=_number, metavar="DEG",
                   help="explicit gait: phase lag between joints in degrees (default 360/N: one wave on the body)")
    g.add_argument("--offset", type=_number, metavar="DEG",
                   help="explicit gait: joint offset psi in degrees; non-zero turns (default 0)")
    c = s.add_argument_group("neural control (report section 3.2.2)")
    c.add_argument("--control", choices=("explicit", "cpg"), default="explicit",
                   help="body shape control: the explicit gait of eq. 3 driving the joint motion (default), "
                        "or the neural CPG whose muscles drive joint torques (--amplitude, --frequency, "
                        "--phase-lag and --offset then do not apply)")
    c.add_argument("--tonic-left", type=_number, default=None, metavar="I",
                   help="tonic drive I_L of the CPG's left side (default 1; larger than the right turns left)")
    c.add_argument("--tonic-right", type=_number, default=None, metavar="I",
                   help="tonic drive I_R of the CPG's right side (default 1)")
    c.add_argument("--cpg-config", type=Path, default=None, metavar="JSON",
                   help="CPG configuration file (default: the bundled 20-oscillator lamprey set-up; "
                        "'python -m fmus.cpg.lamprey' prints it to start from)")
    _add_run_options(s, SWIM_SETTINGS)
    s.add_argument("--ssp", type=Path, default=None, metavar="FILE", help="also write the system as an SSP file")
    s.add_argument("--plot", type=Path, default=None, metavar="PNG",
                   help="link trajectories picture (default: the CSV's name with .png)")
    s.add_argument("--animation", type=Path, default=None, metavar="GIF",
                   help="also write an animated GIF of the body swimming")
    s.add_argument("--fmu-dir", type=Path, default=None, metavar="DIR",
                   help=f"where FMUs are built and reused (default {_cache_dir()})")

    w = sub.add_parser("centering", help="run the report's centering behaviour between walls",
                       description="Co-simulate the report's closed loop of section 5: distance sensors on "
                                   "the head see the walls, the centering controller (eq. 4-5) steers the "
                                   "CPG through its tonic inputs, or the explicit gait through its offset. "
                                   "Writes the head's path (Fig. 15), the sensor readings (Fig. 16) and the "
                                   "control (Fig. 17) as PNG; with --ssp the system as an SSP file.")
    g = w.add_argument_group("set-up (report section 5)")
    g.add_argument("--walls", default="maze", metavar="NAME|FILE",
                   help="wall layout: a bundled one (corridor, bend, maze; default maze) or a .json or "
                        "two-column text file")
    g.add_argument("--control", choices=("cpg", "explicit"), default="cpg",
                   help="CPG steered by tonic inputs (default, the report's), or explicit gait steered by psi")
    g.add_argument("--k", type=_number, default=None, metavar="K", help="eq. 4 gain k (default 0.029)")
    g.add_argument("--k-psi", type=_number, default=None, metavar="K",
                   help="explicit gait: gain of psi = -k_psi (S + tau_psi dS/dt) in rad m (default 0.01)")
    g.add_argument("--tau-psi", type=_number, default=None, metavar="S",
                   help="explicit gait: derivative time tau_psi in s (default 5)")
    g.add_argument("--angles", type=_number, nargs="+", default=None, metavar="DEG",
                   help="aiming angle of each sensor pair on the head, degrees (default 45 90)")
    g.add_argument("--range", type=_number, default=None, metavar="M", help="sensor range in m (default 1)")
    g.add_argument("--noise", type=_number, default=None, metavar="M",
                   help="standard deviation of the sensors' Gaussian noise in m (default 0)")
    g.add_argument("--seed", type=_integer, default=None, help="seed of the sensor noise (default 0)")
    g.add_argument("--start-offset", type=_number, default=None, metavar="M",
                   help="start this far left of the layout's start point (m, negative: right; default 0)")
    _add_run_options(w, SWIM_SETTINGS)
    for action in w._actions:
        if action.dest == "stop_time":
            action.help = ("simulated time in seconds (default: long enough to swim the layout's midline at "
                           "0.25 m/s under the CPG, 0.15 m/s under the explicit gait)")
    w.add_argument("--ssp", type=Path, default=None, metavar="FILE", help="also write the system as an SSP file")
    w.add_argument("--no-run", action="store_true", help="only write the --ssp file")
    w.add_argument("--plots", type=Path, default=None, metavar="PREFIX",
                   help="figures PREFIX_path.png, PREFIX_sensors.png, PREFIX_control.png (default: the CSV's "
                        "name without .csv)")
    w.add_argument("--fmu-dir", type=Path, default=None, metavar="DIR",
                   help=f"where FMUs are built and reused (default {_cache_dir()})")

    r = sub.add_parser("run", help="run an SSP or SSD system",
                       description="Co-simulate a system from an .ssp archive or a loose .ssd file.")
    r.add_argument("system", type=Path, help="the .ssp or .ssd file")
    r.add_argument("--parameter-set", metavar="NAME|FILE.ssv",
                   help="apply a parameter set stored in the system, or an .ssv file, over its values")
    r.add_argument("--set", action="append", default=[], metavar="COMPONENT.VARIABLE=VALUE",
                   help="set a parameter or input start value, after any parameter set "
                        "(repeatable; [*] sets all matches)")
    _add_run_options(r, None)
    r.add_argument("--plots", type=Path, default=None, metavar="PREFIX",
                   help="for a system with distance sensors: figures PREFIX_path.png, PREFIX_sensors.png, "
                        "PREFIX_control.png (default: the CSV's name without .csv)")

    d = sub.add_parser("graph", help="draw a system's wiring",
                       description="Draw the components as blocks and the connections as wires "
                                   "(buses of indexed signals collapsed), as PNG or SVG.")
    d.add_argument("system", type=Path, help="the .ssp or .ssd file")
    d.add_argument("--out", type=Path, required=True, metavar="FILE", help="picture to write (.png or .svg)")

    i = sub.add_parser("info", help="list an FMU's or a system's variables",
                       description="For an FMU: the model and every variable with its causality, type, unit, "
                                   "start value and description (as 'fmpy info' does). For a system (.ssp or "
                                   ".ssd): each component with the same table (start: the value the system "
                                   "binds, marked *, else the FMU's), the connections, the parameter sets it "
                                   "lists, the master settings and the annotations.")
    i.add_argument("path", type=Path, metavar="FMU|SYSTEM", help="an .fmu, .ssp or .ssd file")
    i.add_argument("--json", action="store_true", help="print one JSON object instead of tables")

    q = sub.add_parser("plot", help="draw result columns against time",
                       description="Draw columns of a results CSV (simuun's, or fmpy's) against time, one "
                                   "panel per unit, with the units and descriptions of the CSV's metadata "
                                   "(CSV.csv-metadata.json, which simuun writes beside its results).")
    q.add_argument("result", type=Path, metavar="RESULT.csv", help="the results CSV")
    q.add_argument("variables", nargs="+", metavar="VARIABLE",
                   help="column names; [*] matches any index and * anything, e.g. 'body.link[4].*' "
                        "(quote them for the shell)")
    q.add_argument("--out", type=Path, default=None, metavar="FILE",
                   help="picture to write, .png or .svg (default: RESULT_plot.png)")
    return top


def _settings(args, stored: dict[str, str]) -> MasterSettings:
    return MasterSettings.from_dict(stored, **{k: getattr(args, k) for k in _MASTER_OPTIONS})


def _simulate(system: System, settings: MasterSettings, args) -> tuple[np.ndarray, float]:
    """Simulate, writing the CSV even when the run stops early.

    With ``--outputs`` the run records those outputs and what simuun's figures of the
    system read (:func:`~simuun.metrics.columns_read`), and the CSV holds the chosen ones.
    """
    start = time.perf_counter()
    progress = not args.no_progress and not args.json and sys.stderr.isatty()
    chosen = None if args.outputs is None else args.outputs.split()
    roles = Roles.of(system)
    record = None if chosen is None else chosen + ([] if roles is None else columns_read(roles))
    try:
        result = simulate(system, settings, output=record, progress=progress)
    except SimulationError as exc:
        if args.out is not None and exc.result is not None and len(exc.result):
            _write_results(exc.result, system, chosen, args.out)
            raise type(exc)(f"{exc} (results up to then written to {args.out})", exc.result) from None
        raise
    wall = time.perf_counter() - start
    if args.out is not None:
        _write_results(result, system, chosen, args.out)
    return result, wall


def _write_results(result: np.ndarray, system: System, chosen: list[str] | None, path: Path) -> None:
    """The columns ``chosen`` patterns match (all when None) and the master's own, as CSV
    with its CSVW metadata beside it."""
    if chosen is not None:
        match = pattern_regex(" ".join(chosen))
        result = select_columns(result, [name for name in result.dtype.names[1:]
                                         if match.match(name) or name.startswith("master.")])
    write_results(result, path)
    write_metadata(result, system, path)


def _draw_passage(result: np.ndarray, system: System, roles: Roles, plots: Path) -> dict[str, dict[str, str]]:
    """Figs. 15-17 of a run between walls, as ``PREFIX_path.png`` and so on."""
    layout = layout_of(system.get(f"{roles.sensors}.walls"))
    drawn = {"path": plot_passage(result, roles, layout, plots.with_name(plots.name + "_path.png")),
             "sensors": plot_sensor_readings(result, roles, plots.with_name(plots.name + "_sensors.png"))}
    if roles.controller is not None:
        drawn["control"] = plot_control(result, roles, plots.with_name(plots.name + "_control.png"))
    return {"figures": {k: str(v) for k, v in drawn.items()}}


def _lines(figures: dict[str, object]) -> list[str]:
    """The figures as text, one line per kind."""
    lines = []
    if "U" in figures:
        lines += [f"U     = {figures['U']:+.5f} m/s   (mean swimming velocity; > 0: opposite to the wave)",
                  f"V     = {figures['V']:.5f} m/s    (wave speed f w, w = {figures['wavelength']:.4g} m)",
                  f"|U/V| = {figures['efficiency']:.5f}",
                  f"heading rate = {figures['heading_rate']:+.3e} rad/s"]
    if "cpg_frequency" in figures:
        lines.append(f"CPG frequency = {figures['cpg_frequency']:.4f} Hz, joint amplitudes = "
                     + ", ".join(f"{a:.1f}" for a in figures["joint_amplitudes"]) + " deg")
    if "reached_exit" in figures:
        exit_time = figures["exit_time"]
        lines.append(f"reached the exit: {f'yes, at t = {exit_time:.2f} s' if figures['reached_exit'] else 'no'};  "
                     f"least clearance {figures['min_clearance']:.3f} m"
                     f"{' (touched a wall)' if figures['touched'] else ''};  "
                     f"mean offset from the midline {figures['mean_offset']:.3f} m")
    if "figures" in figures:
        lines.append("figures: " + "  ".join(figures["figures"].values()))
    return lines


def _plots_prefix(args) -> Path | None:
    if args.plots is not None:
        return args.plots
    return args.out.with_suffix("") if args.out is not None else None


def _report(summary: dict, args, lines: list[str]) -> None:
    if args.json:
        print(json.dumps(summary))
    else:
        print("\n".join(lines))


def _files(args, *names: str) -> str:
    """``results: a.csv   system: a.ssp ...`` for the files ``args`` names that were given."""
    labels = {"out": "results", "plot": "plot", "ssp": "system", "animation": "animation"}
    return "   ".join(f"{labels[n]}: {getattr(args, n)}" for n in names if getattr(args, n, None) is not None)


def cmd_build(args) -> int:
    if args.links < 2:
        raise SimuunError(f"--links must be at least 2, got {args.links}")
    actuations = ACTUATIONS if args.actuation == "both" else (args.actuation,)
    try:
        built = build_fmus(args.links, args.out, args.kinds, actuations, tuple(args.sensors))
    except BuildError as exc:
        raise SimuunError(str(exc)) from None
    for spec, path in built.items():
        print(f"{spec.kind:11s} {path}")
    return 0


def _swimmer(args) -> Swimmer | CpgSwimmer:
    """The swimmer the ``swim`` options describe (over a ``--preset``); options of the other
    control are refused."""
    if args.links is not None and args.links < 2:
        raise SimuunError(f"--links must be at least 2, got {args.links}")
    body = {k: v for k, v in dict(n_links=args.links, link_length=args.link_length, link_mass=args.link_mass,
                                  lambda_t=args.lambda_t, lambda_n=args.lambda_n,
                                  distributed_drag=args.distributed_drag).items() if v is not None}
    cpg_options = {"tonic_left": args.tonic_left, "tonic_right": args.tonic_right, "config": args.cpg_config}
    gait_options = {"amplitude": args.amplitude, "frequency": args.frequency, "phase_lag": args.phase_lag,
                    "offset": args.offset}
    if args.control == "cpg":
        if args.preset is not None:
            raise SimuunError(f"--preset {args.preset} swims with the explicit gait; drop --control cpg")
        given = [k for k, v in gait_options.items() if v is not None]
        if given:
            raise SimuunError(f"--{given[0].replace('_', '-')} shapes the explicit gait; under --control cpg "
                              "the CPG sets the wave (use --tonic-left/--tonic-right)")
        return CpgSwimmer(**body, **{k: v for k, v in cpg_options.items() if v is not None})
    given = [k for k, v in cpg_options.items() if v is not None]
    if given:
        raise SimuunError(f"--{'cpg-config' if given[0] == 'config' else given[0].replace('_', '-')} "
                          "needs --control cpg")
    angles = {k: math.radians(v) for k, v in gait_options.items() if v is not None and k != "frequency"}
    gait = {**angles, **({"frequency": args.frequency} if args.frequency is not None else {})}
    if args.preset is not None:
        return Swimmer.eel(PRESETS[args.preset], **body, **gait)
    return Swimmer(**body, **gait)


def cmd_swim(args) -> int:
    system = _swimmer(args).system(args.fmu_dir or _cache_dir())
    settings = _settings(args, SWIM_SETTINGS.as_dict())
    if args.ssp is not None:
        write_ssp(system, args.ssp, settings)
    if args.out is None:
        args.out = Path("swim.csv")
    result, wall = _simulate(system, settings, args)
    figures = summary(result, system)
    args.plot = args.plot or args.out.with_suffix(".png")
    roles = Roles.of(system)
    plot_trajectories(result, roles, args.plot)
    if args.animation is not None:
        animate_body(result, roles, args.animation)
    report = {**figures, "wall_time_s": wall, "stop_time": settings.stop_time, "step": settings.step,
              "csv": str(args.out), "plot": str(args.plot)}
    report.update({key: str(getattr(args, key)) for key in ("ssp", "animation") if getattr(args, key) is not None})
    lines = [*_lines(figures), f"simulated {settings.stop_time:g} s in {wall:.2f} s wall time "
                                f"({settings.stop_time / wall:.1f}x real time)",
             _files(args, "out", "plot", "ssp", "animation")]
    _report(report, args, lines)
    return 0


def cmd_run(args) -> int:
    with tempfile.TemporaryDirectory(prefix="simuun_ssp_") as workdir:
        system, stored = read_system(args.system, workdir, parameter_set=args.parameter_set)
        for assignment in args.set:
            ref, eq, value = assignment.partition("=")
            if not eq:
                raise SimuunError(f"--set '{assignment}' is not of the form component.variable=value")
            system.set(ref.strip(), value.strip())
        try:
            roles = Roles.of(system)
        except SimuunError as exc:
            raise SimuunError(f"{args.system.name}: {exc}") from None
        settings = _settings(args, stored)
        result, wall = _simulate(system, settings, args)
        figures = {} if roles is None else summary(result, system)
        plots = _plots_prefix(args)
        if roles is not None and roles.sensors is not None and plots is not None:
            figures.update(_draw_passage(result, system, roles, plots))
    report = {"wall_time_s": wall, "stop_time": settings.stop_time, "step": settings.step,
              "algorithm": settings.algorithm, "rows": int(len(result)), **figures}
    if args.out is not None:
        report["csv"] = str(args.out)
    lines = [f"simulated {settings.stop_time:g} s of '{system.name}' ({len(system.components)} components, "
             f"{len(system.connections)} connections) in {wall:.2f} s", *_lines(figures), _files(args, "out")]
    _report(report, args, lines)
    return 0


def cmd_centering(args) -> int:
    options = {"walls": args.walls, "control": args.control, "k": args.k, "k_psi": args.k_psi,
               "tau_psi": args.tau_psi, "range": args.range,
               "noise": args.noise, "seed": args.seed, "start_offset": args.start_offset}
    if args.angles is not None:
        options["angles"] = tuple(math.radians(a) for a in args.angles)
        options["sensor_links"] = (1,) * len(args.angles)
    if args.no_run and args.ssp is None:
        raise SimuunError("--no-run needs --ssp FILE")
    fmu_dir = args.fmu_dir or _cache_dir()
    setup = Centering(**{k: v for k, v in options.items() if v is not None}).calibrated(fmu_dir)
    system = setup.system(fmu_dir)
    settings = _settings(args, setup.settings().as_dict())
    if args.ssp is not None:
        write_ssp(system, args.ssp, settings)
        if args.no_run:
            print(f"system written to {args.ssp}; run it with: simuun run {args.ssp} --out results/centering.csv")
            return 0
    if args.out is None:
        args.out = Path("centering.csv")
    result, wall = _simulate(system, settings, args)
    figures = centering_metrics(result, system).as_dict()
    figures.update(_draw_passage(result, system, Roles.of(system), _plots_prefix(args)))
    report = {**figures, "wall_time_s": wall, "stop_time": settings.stop_time, "csv": str(args.out)}
    lines = [f"simulated {settings.stop_time:g} s of '{system.name}' in {wall:.2f} s", *_lines(figures),
             _files(args, "out", "ssp")]
    _report(report, args, lines)
    return 0


def cmd_graph(args) -> int:
    with tempfile.TemporaryDirectory(prefix="simuun_ssp_") as workdir:
        system, _ = read_system(args.system, workdir)
        path = draw_system(system, args.out)
    for bus in collapse_buses(system):
        print(bus)
    print(f"wiring of '{system.name}' drawn to {path}")
    return 0


def cmd_info(args) -> int:
    found = info(args.path)
    print(json.dumps(found, default=str) if args.json else describe(found))
    return 0


def cmd_plot(args) -> int:
    try:
        result = read_csv(args.result)
    except ValueError as exc:   # numpy's parser: a malformed row
        raise SimuunError(f"{args.result}: not a results CSV ({exc})") from None
    columns = [name for name in (result.dtype.names or ()) if name != "time"]
    if "time" not in (result.dtype.names or ()):
        raise SimuunError(f"{args.result}: no 'time' column")
    chosen: list[str] = []
    for pattern in args.variables:
        match = pattern_regex(pattern)
        found = [name for name in columns if match.match(name)]
        if not found:
            shown = ", ".join(columns[:6]) + (f", ... ({len(columns)} columns)" if len(columns) > 6 else "")
            raise SimuunError(f"{args.result}: no column matches '{pattern}'; it has {shown}")
        chosen += [name for name in found if name not in chosen]
    out = args.out or args.result.with_name(args.result.stem + "_plot.png")
    print(f"{len(chosen)} columns drawn to {plot_columns(result, chosen, out, read_metadata(args.result))}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    command = {"build": cmd_build, "swim": cmd_swim, "centering": cmd_centering, "run": cmd_run,
               "graph": cmd_graph, "info": cmd_info, "plot": cmd_plot}[args.command]
    try:
        return command(args)
    except SimulationInterrupted as exc:
        print(f"simuun: {exc}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("simuun: interrupted", file=sys.stderr)
        return 130
    except SimuunError as exc:
        print(f"simuun: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"simuun: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
