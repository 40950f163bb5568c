"""The ``simuun`` command line: a thin layer over the Python API.

    simuun build --links 7 --out fmus/         build the FMUs of every kind
    simuun swim [--amplitude 30 ...]           run the report's swimmer
    simuun crawl [--mu-n 0.4 ...]              run the report's crawler (ground friction)
    simuun run SYSTEM.ssp [--set c.v=x ...]    run any SSP/SSD system
    simuun graph SYSTEM.ssp --out wiring.png   draw a system's wiring
    simuun sweep swim --vary amplitude=10:80:10 --out table.csv    a parameter sweep
    simuun experiment fig10 --out docs/        one of the report's studies
    simuun info FMU|SYSTEM [--json]            list the variables, components, connections
    simuun plot RESULT.csv VARIABLE...         draw result columns against time
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from fmpy.util import read_csv

from fmus.cpg.gait import GAITS
from fmus.drag_model.friction import PARAMETERS, CoefficientError, GroundFriction
from fmus.sensors.walls import bundled_layouts
from orchestrator.coupling import ACCELERATIONS, EXTRAPOLATIONS
from orchestrator.diagram import collapse_buses, draw_system
from orchestrator.errors import SimulationError, SimuunError
from orchestrator.interrupt import GRACE, Interrupted, raising
from orchestrator.exchange import pattern_regex
from orchestrator.master import SimulationInterrupted, simulate
from orchestrator.results import read_metadata, select_columns, write_metadata, write_results
from orchestrator.settings import ALGORITHMS, ON_DIVERGENCE, MasterSettings
from orchestrator.ssp import read_system, write_ssp
from orchestrator.system import System

from .build import ACTUATIONS, KINDS, BuildError, build_fmus
from .centering import CPG_GAIN, CPG_WINDOW, DRIVE, K_PSI, LINK_WIDTH, REPORT_SETUP, TAU_PSI, Centering, layout_of
from .crawlers import COUPLINGS, Crawler
from .crawlers import STEPS_PER_PERIOD as CRAWL_STEPS_PER_PERIOD   # swimmers' has the same name
from .figures import animate_body, plot_columns, plot_control, plot_passage, plot_sensor_readings, plot_trajectories
from .info import describe, info
from .metrics import MetricsUnavailable, centering_metrics, columns_read, summary
from .roles import Roles
from .sweeps import combine, parse_vary, read_cases, run_sweep, study_of
from .swimmers import EMBEDDED_STEPS_PER_PERIOD, GAIT_BEND, STEPS_PER_PERIOD, SWIM_SETTINGS, Body, CpgSwimmer, Swimmer

_METAVARS = {"1": "MU", "m/s": "M/S", "N.s/m": "NS/M", "m/s2": "M/S2"}   # crawl's friction options, by unit


PRESETS = {"eel": "forward", "eel-backward": "backward"}   # --preset: the direction of Swimmer.eel
CENTERING_PRESETS = {"report": REPORT_SETUP}                 # simuun centering --preset, per control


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


def _add_link_options(g: argparse._ArgumentGroup) -> None:
    """The body's links, for swim and crawl (None: not given, so that a preset's values stand)."""
    g.add_argument("--links", type=_integer, default=None, help="number of links N (default 7)")
    g.add_argument("--link-length", type=_number, default=None, metavar="M", help="link length in m (default 0.1)")
    g.add_argument("--link-mass", type=_number, default=None, metavar="KG", help="link mass in kg (default 0.1)")


def _add_gait_options(g: argparse._ArgumentGroup) -> None:
    """The explicit gait of eq. 3 and its variations (:mod:`fmus.cpg.gait`), for swim and crawl."""
    g.add_argument("--gait", choices=GAITS, default=None,
                   help="explicit gait: the joint law phi_i = sigma_i [A_i sin(2 pi f t + k_i phi_lag) - psi]: "
                        "travelling (eq. 3, k_i = i, sigma_i = 1; default), rotation in place (the rear half the "
                        "front half turned 180 deg: k_i = min(i, N-i), sigma_i = sign(N-2i)) or parking sideways "
                        "(the rear half the front half's mirror image: k_i = min(i, N-i), sigma_i = 1)")
    g.add_argument("--amplitude", type=_number, nargs="+", metavar="DEG",
                   help="explicit gait: joint amplitude A in degrees, one for every joint or one per joint "
                        "(N-1 values, head first; default 30)")
    g.add_argument("--frequency", type=_number, metavar="HZ", help="explicit gait: wave frequency f (default 1)")
    g.add_argument("--phase-lag", type=_number, metavar="DEG",
                   help="explicit gait: phase lag between joints in degrees (default 360/N: one wave on the body)")
    g.add_argument("--offset", type=_number, metavar="DEG",
                   help="explicit gait: joint offset psi in degrees; travelling: non-zero turns (default 0); "
                        f"rotation and parking: bends the half-bodies, its sign sets the direction (default "
                        f"{math.degrees(GAIT_BEND):g})")


def _add_figure_options(p: argparse.ArgumentParser) -> None:
    """A locomotor run's files beside its CSV, for swim and crawl."""
    p.add_argument("--ssp", type=Path, default=None, metavar="FILE", help="also write the system as an SSP file")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG",
                   help="link trajectories picture (default: the CSV's name with .png)")
    p.add_argument("--animation", type=Path, default=None, metavar="GIF",
                   help="also write an animated GIF of the body moving")
    p.add_argument("--fmu-dir", type=Path, default=None, metavar="DIR",
                   help=f"where FMUs are built and reused (default {_cache_dir()})")


def _add_run_options(p: argparse.ArgumentParser, defaults: MasterSettings | None,
                     step_default: str | None = None) -> None:
    """Master options; unset ones come from ``defaults`` (swim) or the system file (run)."""
    def default(name: str) -> str:
        if name == "step" and step_default:
            return step_default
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
                   help="space-separated component.variable patterns (*, ? and [*] allowed; each must match a "
                        "connected input) of the inputs that extrapolation, iteration and step control act on "
                        f"({default('predict')})")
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


class UsageError(SimuunError):
    """Options a command cannot take; the command line exits with status 2."""


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line, pointing at --help, instead of the whole usage text.

    They are raised rather than printed, so that a sweep can record a case whose option
    value the command refuses and go on with the others.
    """

    def error(self, message: str):
        raise UsageError(f"{self.prog}: error: {message} (see '{self.prog} --help')")


def add_parapodia_options(p: argparse.ArgumentParser, fluid: bool = True) -> None:
    """The options of a body with parapodia and their stroke (read by :func:`parapodia_options`);
    ``fluid``: with the appendages' drag coefficients (a swimmer's)."""
    g = p.add_argument_group("parapodia (report section 2.1, Fig. 3-f; explicit gait only)")
    g.add_argument("--parapodia", type=_integer, nargs="*", default=None, metavar="LINK",
                   help="give these links (head = 1; no LINK: every link) twin appendages on active joints at "
                        "their sides, driven by the stroke alpha_i = A_p sin(2 pi f t + i phi_lag + phi_p) on "
                        "the left and -alpha_i on the right, and " + ("dragged by the fluid" if fluid else
                                                                      "rubbing on the ground (its friction law)")
                        + " from their own velocities")
    g.add_argument("--stroke-amplitude", type=_number, metavar="DEG",
                   help="stroke amplitude A_p in degrees (default 30)")
    g.add_argument("--stroke-phase", type=_number, metavar="DEG",
                   help="stroke phase phi_p in degrees: link i's stroke leads eq. 3's joint i by phi_p; with no "
                        "--offset, phi_p and phi_p + 180 are mirror images of one gait (default 0)")
    g.add_argument("--parapodium-length", type=_number, metavar="M", help="appendage length in m (default 0.03)")
    g.add_argument("--parapodium-mass", type=_number, metavar="KG", help="appendage mass in kg (default 0.005)")
    g.add_argument("--parapodium-width", type=_number, metavar="M",
                   help="appendage width in m (a flat plate; sets its inertia; default 0.01)")
    if fluid:
        g.add_argument("--parapodium-lambda-t", type=_number, metavar="KG/M",
                       help="drag coefficient along each appendage (eq. 1 at its centre; default 0.1)")
        g.add_argument("--parapodium-lambda-n", type=_number, metavar="KG/M",
                       help="drag coefficient across each appendage, the paddle's (default 1)")


_STROKE = ("stroke_amplitude", "stroke_phase")
_APPENDAGE = ("parapodium_length", "parapodium_mass", "parapodium_width", "parapodium_lambda_t",
              "parapodium_lambda_n")


def parapodia_options(args, n_links: int) -> dict[str, object]:
    """The body's and gait's parapodia fields from :func:`add_parapodia_options`'s options
    (empty without ``--parapodia``; its other options then refused)."""
    if args.parapodia is None:
        given = [k for k in _STROKE + _APPENDAGE if getattr(args, k, None) is not None]
        if given:
            raise SimuunError(f"--{given[0].replace('_', '-')} needs --parapodia")
        return {}
    fields: dict[str, object] = {"parapodia": tuple(args.parapodia) or tuple(range(1, n_links + 1))}
    fields.update({k: math.radians(getattr(args, k)) for k in _STROKE if getattr(args, k) is not None})
    fields.update({k: getattr(args, k) for k in _APPENDAGE if getattr(args, k, None) is not None})
    return fields


def _add_drag_options(g) -> None:
    """The fluid drag's options, for swim and centering (None: not given, so that a preset's
    values or Body's defaults stand)."""
    g.add_argument("--lambda-t", type=_number, default=None, metavar="KG/M",
                   help="tangential drag coefficient lambda_T (default 1: smooth body; 10 with --lambda-n 1: rough)")
    g.add_argument("--lambda-n", type=_number, default=None, metavar="KG/M",
                   help="normal drag coefficient lambda_N (default 10: smooth body)")
    g.add_argument("--distributed-drag", action="store_const", const=True, default=None,
                   help="integrate the drag along each link instead of at its centre")


def _drag(args) -> dict[str, object]:
    """The drag options given (:func:`_add_drag_options`), as Body's fields."""
    return {k: v for k, v in dict(lambda_t=args.lambda_t, lambda_n=args.lambda_n,
                                  distributed_drag=args.distributed_drag).items() if v is not None}


def parser() -> argparse.ArgumentParser:
    top = _Parser(
        prog="simuun",
        description="Undulatory locomotion as FMI 2.0 co-simulation (SIMUUN re-created).")
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    b = sub.add_parser("build", help="build the FMUs for a number of links",
                       description="Build FMI 2.0 Co-Simulation FMUs of every kind (or those chosen) for N "
                                   "links into a folder, for use in any FMI tool: the body chain (prescribed "
                                   "joint motion and joint torques), the fluid drag, the ground friction, the explicit gait, the "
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
    b.add_argument("--parapodia", type=_integer, nargs="*", default=None, metavar="LINK",
                   help="give the body chain and the gait twin parapodia (report section 2.1, Fig. 3-f) on "
                        "these links, head = 1 (no LINK: on every link); the body chain is then built for "
                        "prescribed joint motion only (appendages cannot be torque-driven)")
    b.add_argument("--out", type=Path, default=Path("fmus_built"), metavar="DIR",
                   help="folder for the FMUs (default ./fmus_built)")

    s = sub.add_parser("swim", help="run the report's swimmer (explicit gait or neural CPG)",
                       description="Co-simulate the N-link swimmer (report sections 3-4): gait, body "
                                   "and drag FMUs, or with --control cpg the neural CPG, a torque-driven "
                                   "body and drag FMUs. Prints U, V and |U/V| (under --gait rotation the heading rate, under --gait parking the sideways velocity).")
    g = s.add_argument_group("swimmer (report sections 3.1, 3.2.1)")
    g.add_argument("--preset", choices=tuple(PRESETS),
                   help="the eel of section 6 swimming forward (head first, the amplitude growing towards the "
                        "tail) or backward (tail first, a uniform amplitude): 20 links, L = 0.22 m, M = 13 g, "
                        "lambda_N = 0.5, lambda_T = 0.01, f = 2 Hz; the options below given as well override it")
    _add_link_options(g)
    _add_drag_options(g)
    g.add_argument("--coupling", choices=COUPLINGS, default=None,
                   help="embedded: the body evaluates the drag from its own motion inside its integration, "
                        f"at {EMBEDDED_STEPS_PER_PERIOD} steps per wave period (the explicit gait's default); "
                        "under --control cpg, the body stepping after the CPG (gauss-seidel) and following its "
                        "muscles' quadratic; separate: a drag model FMU beside the body, its forces extrapolated "
                        "over shorter steps (the default with --parapodia)")
    _add_gait_options(g)
    add_parapodia_options(s)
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
    _add_run_options(s, SWIM_SETTINGS, f"default: 1/({EMBEDDED_STEPS_PER_PERIOD} f) embedded, "
                                        f"{Swimmer().settings().step:.4g} for the default swimmer; separate: from "
                                        f"the drag coupling's gain, at most 1/({STEPS_PER_PERIOD} f), "
                                        f"{Swimmer(coupling='separate').settings().step:g} for the default swimmer; "
                                        f"{CpgSwimmer().settings().step:g} under --control cpg, "
                                        f"{CpgSwimmer(coupling='separate').settings().step:g} separate")
    _add_figure_options(s)

    k = sub.add_parser("crawl", help="run the report's crawler: the explicit gait on the ground",
                       description="Co-simulate the N-link crawler (report sections 2.2, 3.2.1): gait and body "
                                   "FMUs, the body carrying the ground friction in its own integration "
                                   "(--coupling embedded, the default), or a friction FMU beside it. Prints "
                                   "U, V and |U/V|. Friction per link: F_d = -W [muC_d + (muS_d - muC_d) "
                                   "exp(-(v_d/v_S)^2)] tanh(v_d/v_eps) - c_d v_d, d = T, N, W = m g, "
                                   "muS_d = r_S muC_d.")
    g = k.add_argument_group("crawler (report sections 2.2, 3.2.1)")
    _add_link_options(g)
    _add_gait_options(g)
    f = k.add_argument_group("ground friction (report 2.2)")
    for name, start, unit, meaning in PARAMETERS:
        f.add_argument(f"--{name.replace('_', '-')}", type=_number, default=None,
                       metavar="R" if name == "stiction_ratio" else _METAVARS[unit],
                       help=f"{meaning} (default {start:g}{'' if unit == '1' else ' ' + unit})")
    f.add_argument("--coupling", choices=COUPLINGS, default="embedded",
                   help="embedded: the body evaluates the friction from its own motion inside its L-stable "
                        "(ROS34PW2) integration, at the gait's step (default); separate: a friction FMU beside "
                        "the body, its forces held over steps short enough for stability (slow)")
    add_parapodia_options(k, fluid=False)
    _add_run_options(k, Crawler().settings(), f"default: 1/({CRAWL_STEPS_PER_PERIOD} f), the gait's; under "
                                             "--coupling separate "
                                             "v_eps / (g r_S muC), 0.196 ms by default")
    _add_figure_options(k)

    w = sub.add_parser("centering", help="run the report's centering behaviour between walls",
                       description="Co-simulate the report's closed loop of section 5: distance sensors on "
                                   "the head see the walls, the centering controller (eq. 4-5) steers the "
                                   "CPG through its tonic inputs, or the explicit gait through its offset. "
                                   "Writes the head's path (Fig. 15), the sensor readings (Fig. 16) and the "
                                   "control (Fig. 17) as PNG; with --ssp the system as an SSP file.")
    g = w.add_argument_group("set-up (report section 5)")
    g.add_argument("--walls", default="maze", metavar="NAME|FILE",
                   help=f"wall layout: a bundled one ({', '.join(bundled_layouts())}; default maze, 1 m wide with "
                        "four right-angle corners and a dead end) or a .json or two-column text file")
    solid = g.add_mutually_exclusive_group()
    solid.add_argument("--walls-solid", dest="solid", action="store_const", const=True, default=None,
                       help="the walls push back: penalty contact with friction on every link (default)")
    solid.add_argument("--walls-ghost", dest="solid", action="store_const", const=False,
                       help="the walls are only seen: the body passes through them")
    g.add_argument("--control", choices=("cpg", "explicit"), default="cpg",
                   help="CPG steered by tonic inputs (default, the report's), or explicit gait steered by psi")
    g.add_argument("--preset", choices=tuple(CENTERING_PRESETS),
                   help="report: the report's set-up (k = 0.029 on the latest readings; explicit gait: k_psi = "
                        "0.01 rad m, tau_psi = 5 s, a uniform A = 30 deg), which follows gentle bends (--walls bends) "
                        "but not corners; options given as well override it")
    g.add_argument("--k", type=_number, default=None, metavar="K",
                   help=f"eq. 4 gain k in m (default {CPG_GAIN['smooth']:g} for the smooth body, {CPG_GAIN['rough']:g} for "
                        "the rough; the report's 0.029 is --preset report)")
    g.add_argument("--drive", type=_number, default=None, metavar="I",
                   help="CPG: nominal tonic drive of both sides, eq. 4's 1, which also bounds |k S| so that the "
                        "drives stay within [0, 2 I] (default " + " for the smooth body, ".join(
                            f"{DRIVE[b]:g}" for b in ("smooth", "rough")) + " for the rough, which turns most "
                        "sharply between the drives 0 and 1.5)")
    g.add_argument("--k-psi", type=_number, default=None, metavar="K",
                   help="explicit gait: gain of psi = -k_psi (S + tau_psi dS/dt) in rad m (default "
                        + " for the smooth body, ".join(f"{K_PSI[b]:g}" for b in ("smooth", "rough")) + " for the rough)")
    g.add_argument("--tau-psi", type=_number, default=None, metavar="S",
                   help="explicit gait: derivative time tau_psi in s (default "
                        + " for the smooth body, ".join(f"{TAU_PSI[b]:g}" for b in ("smooth", "rough")) + " for the rough)")
    g.add_argument("--window", type=_number, default=None, metavar="S",
                   help=f"average S over this many seconds (default under the CPG {CPG_WINDOW['smooth']:g} s, one cycle "
                        f"of its rhythm, for the smooth body, {CPG_WINDOW['rough']:g} s for the rough; under the "
                        "explicit gait one wave period, 1/f; 0: the latest reading)")
    g.add_argument("--angles", type=_number, nargs="+", default=None, metavar="DEG",
                   help="aiming angle of each sensor pair on the leading link (the head; the tail of a rough body "
                        "under the CPG), degrees from the direction of travel (default 45 90; 30 60 for the rough body under the "
                        "explicit gait)")
    g.add_argument("--range", type=_number, default=None, metavar="M", help="sensor range in m (default 1)")
    g.add_argument("--noise", type=_number, default=None, metavar="M",
                   help="standard deviation of the sensors' Gaussian noise in m (default 0)")
    g.add_argument("--seed", type=_integer, default=None, help="seed of the sensor noise (default 0)")
    g.add_argument("--start-offset", type=_number, default=None, metavar="M",
                   help="start this far left of the layout's start point (m, negative: right; default 0)")
    g.add_argument("--wall-stiffness", type=_number, default=None, metavar="N/M",
                   help="solid walls: contact stiffness k_c in N/m (default 1e4)")
    g.add_argument("--wall-damping", type=_number, default=None, metavar="NS/M",
                   help="solid walls: contact damping c_c in N s/m (default 10)")
    g.add_argument("--wall-friction", type=_number, default=None, metavar="MU",
                   help="solid walls: wall friction coefficient (default 0.3)")
    g.add_argument("--link-width", type=_number, default=None, metavar="M",
                   help=f"links' width for contact and clearance in m (default {LINK_WIDTH:g})")
    b = w.add_argument_group("body and drag (as for simuun swim; lambda_T > lambda_N: the rough body, which "
                             "swims tail first under the CPG, so the sensors go on its tail)")
    _add_link_options(b)
    _add_drag_options(b)
    b.add_argument("--amplitude", type=_number, nargs="+", default=None, metavar="DEG",
                   help="explicit gait: joint amplitude A in degrees, one for every joint or one per joint (default: "
                        "growing along the body, from 10 to 35 deg on the smooth body, 20 to 70 on the rough, so "
                        "that the head, which carries the sensors, yaws little)")
    b.add_argument("--frequency", type=_number, default=None, metavar="HZ",
                   help="explicit gait: wave frequency f (default 1)")
    _add_run_options(w, SWIM_SETTINGS)
    for action in w._actions:
        if action.dest == "stop_time":
            action.help = ("simulated time in seconds (default: long enough to swim the layout's midline at "
                           "0.25 m/s under the CPG, 0.15 m/s under the explicit gait; the run ends sooner when "
                           "the head crosses the exit)")
    w.add_argument("--run-past-exit", dest="stop_at_exit", action="store_false", default=None,
                   help="run on to the stop time after the head crossed the layout's exit line (default: the "
                        "run ends there)")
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

    v = sub.add_parser("sweep", help="run a command or a system over many cases, in parallel, into one table",
                       allow_abbrev=False,
                       description="Run 'simuun swim', 'simuun crawl' or 'simuun centering' (with that command's options as fixed "
                                   "values), or an .ssp/.ssd system as 'simuun run' runs it, for every case: the "
                                   "cartesian product of the --vary values, times the rows of --cases. One CSV "
                                   "row per case, written as it finishes: the varied columns, the figures "
                                   "'--json' gives (U, V, efficiency, heading_rate, ...), wall_time_s, status "
                                   "(ok or error) and error. A failing case is recorded and the others go on; "
                                   "the exit status is 1 if any failed.",
                       epilog="examples:\n"
                              "  simuun sweep swim --vary amplitude=10:80:10 --vary frequency=0.5,1,2 --out a.csv\n"
                              "  simuun sweep swim --lambda-t 10 --lambda-n 1 --vary amplitude=30,60 --out rough.csv\n"
                              "  simuun sweep swimmer.ssp --vary drag.lambda_n=1:10:1 --stop-time 5 --out n.csv",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    v.add_argument("study", metavar="swim|crawl|centering|SYSTEM",
                   help="the command to run, or an .ssp/.ssd file; options after it that the sweep does not "
                        "take are that command's (or 'simuun run's) options, the same for every case")
    v.add_argument("--vary", action="append", default=[], metavar="OPTION=VALUES",
                   help="vary an option (its name without dashes, e.g. amplitude, lambda-t; for a system "
                        "component.variable, [*] allowed) over a comma list 10,20,30 or an inclusive range "
                        "START:STOP:STEP such as 10:80:10 (repeatable: every combination is a case)")
    v.add_argument("--cases", type=Path, metavar="FILE.csv",
                   help="one case per row, the header naming the columns (e.g. lambda-t,lambda-n with rows "
                        "1,10 and 10,1); an empty cell keeps the default; combined with --vary as a product")
    v.add_argument("--out", type=Path, required=True, metavar="TABLE.csv", help="the table to write")
    v.add_argument("--resume", action="store_true",
                   help="keep the rows of an existing table that succeeded and run only the other cases")
    v.add_argument("--workers", type=_integer, default=None, metavar="N",
                   help=f"local worker processes (default: the number of cores, {os.cpu_count()}; 1 runs the "
                        "cases one after another in this process)")
    v.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the cases on the Dask cluster of this scheduler (e.g. tcp://host:8786) instead "
                        "of local workers; needs 'pip install simuun[dask]' here and simuun on the workers "
                        "(give each worker one thread: a worker runs one case at a time); a system file "
                        "must be readable at the same path on the workers")
    v.add_argument("--results", type=Path, default=None, metavar="DIR",
                   help="also write each case's recorded outputs to DIR/case_NNNN.csv (numbered in case "
                        "order; column 'results')")
    v.add_argument("--json", action="store_true",
                   help="print a JSON summary (cases, ran, kept, failed, wall time) as the last line")
    v.add_argument("--no-progress", action="store_true", help="do not draw a progress bar")

    e = sub.add_parser("experiment", help="run one of the report's studies and draw its figure",
                       description="Run a study of the report through 'simuun sweep' and write its table "
                                   "(DIR/NAME.csv) and figure (DIR/NAME.png): fig10 (U and |U/V| against the "
                                   "amplitude and frequency, smooth and rough body), fig11 (U against "
                                   "lambda_N/lambda_T), fig12 (turning paths), fig18 (the eel forward and "
                                   "backward, against D'Aout & Aerts 1999).")
    e.add_argument("name", choices=("fig10", "fig11", "fig12", "fig18", "all"), help="the study")
    e.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the tables and figures")
    e.add_argument("--resume", action="store_true",
                   help="keep the rows of the study's existing table and run only the cases it lacks "
                        "(without it the table is started again)")
    e.add_argument("--stop-time", type=_number, default=None, metavar="S",
                   help="simulated time of every case (default 15, the report's runs)")
    e.add_argument("--workers", type=_integer, default=None, metavar="N",
                   help=f"local worker processes (default {os.cpu_count()})")
    e.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler's cluster instead")
    e.add_argument("--fmu-dir", type=Path, default=None, metavar="DIR",
                   help=f"where FMUs are built and reused (default {_cache_dir()})")
    e.add_argument("--no-progress", action="store_true", help="do not draw progress bars")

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


def _stored_settings(args, stored: dict[str, str]) -> MasterSettings:
    """The settings of ``simuun run``: those of the system file, then the options; a
    fault of the file's own settings names the file."""
    try:
        return _settings(args, stored)
    except SimuunError as exc:
        try:
            MasterSettings.from_dict(stored)
        except SimuunError:
            raise SimuunError(f"{args.system.name}: {exc}") from None
        raise


def _simulate(system: System, settings: MasterSettings, args,
              scratch: Path | None = None) -> tuple[np.ndarray, float]:
    """Simulate, writing the CSV even when the run stops early; FMUs are unpacked into
    ``scratch`` (a temporary folder of the command's) when given.

    With ``--outputs`` the run records those outputs and what simuun's figures of the
    system read (:func:`~simuun.metrics.columns_read`), and the CSV holds the chosen ones.
    """
    start = time.perf_counter()
    chosen = None if args.outputs is None else args.outputs.split()
    judged = [r for r in (Roles.of(system), *Roles.members(system).values()) if r is not None]
    record = None if chosen is None else chosen + [c for r in judged for c in columns_read(r)]

    def abandon(result: np.ndarray, signum: int) -> None:
        """An FMU stuck in native code after a signal: keep what there is, then exit."""
        kept = ""
        if args.out is not None and len(result):
            try:
                _write_results(result, system, chosen, args.out)
                kept = f"; results up to then written to {args.out}"
            except SimuunError as exc:
                kept = f"; {exc}"
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
        _say(f"simuun: interrupted by {signal.Signals(signum).name}; a component did not return from its "
             f"call within {2 * GRACE:g} s, so the run was abandoned{kept}")

    try:
        result = simulate(system, settings, output=record, progress=_progress(args), workdir=scratch,
                          on_hang=abandon)
    except SimulationError as exc:
        if args.out is not None and exc.result is not None and len(exc.result):
            _write_results(exc.result, system, chosen, args.out)
            exc.args = (f"{exc} (results up to then written to {args.out})",)
        raise
    wall = time.perf_counter() - start
    if args.out is not None:
        _write_results(result, system, chosen, args.out)
    return result, wall


def _passage_figures(plots: Path) -> dict[str, Path]:
    """The files of Figs. 15-17 for the prefix ``plots``: ``PREFIX_path.png`` and so on."""
    return {kind: plots.with_name(f"{plots.name}_{kind}.png") for kind in ("path", "sensors", "control")}


def _figure_files(plots: Path | None) -> dict[str, Path]:
    """The passage figures as outputs to check, by label (none without a prefix)."""
    return {} if plots is None else {f"--plots {kind} figure": path for kind, path in _passage_figures(plots).items()}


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
    files = _passage_figures(plots)
    drawn = {"path": plot_passage(result, roles, layout, files["path"]),
             "sensors": plot_sensor_readings(result, roles, files["sensors"])}
    if roles.controller is not None:
        drawn["control"] = plot_control(result, roles, files["control"])
    return {"figures": {k: str(v) for k, v in drawn.items()}}


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file, through links too."""
    try:
        return os.path.samefile(a, b)
    except OSError:  # one is not there yet: compare where both would be
        return a.resolve() == b.resolve()


def _progress(args) -> bool:
    """Whether to show progress: on a terminal, unless --no-progress or --json."""
    return not getattr(args, "no_progress", False) and not getattr(args, "json", False) and sys.stderr.isatty()


def _show_builds() -> None:
    """Print simuun.build's "building X.fmu" on standard error (a build takes seconds)."""
    log = logging.getLogger("simuun.build")
    if not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False


def _say(message: str) -> None:
    """A last word on standard error, which may be gone (SIGHUP: the terminal closed)."""
    try:
        print(message, file=sys.stderr, flush=True)
    except OSError:
        pass


def _check_files(outputs: dict[str, Path | None], inputs: dict[str, Path | None]) -> None:
    """Refuse, before anything is written, an output that is one of the inputs (writing
    it would destroy them) or that another output names too (one would replace the other)."""
    given = [(label, Path(path)) for label, path in outputs.items() if path is not None]
    for k, (label, path) in enumerate(given):
        for what, source in inputs.items():
            if source is not None and _same_file(path, Path(source)):
                raise SimuunError(f"{label} '{path}' is {what} '{source}': writing it would overwrite that input")
        for other, earlier in given[:k]:
            if _same_file(path, earlier):
                raise SimuunError(f"{label} '{path}' and {other} '{earlier}' are the same file")


def _inputs(system: System, **files: Path | None) -> dict[str, Path | None]:
    """The files a command reads: ``files`` (by label) and the FMU of every component."""
    fmus = {f"the FMU of component '{name}'": c.fmu for name, c in system.components.items()}
    return {**files, **fmus}


def _judged(result: np.ndarray, system: System) -> tuple[dict[str, object], str | None]:
    """The figures of a run, or none and why (too short for U, a body that does not
    undulate): the results stand either way."""
    try:
        return summary(result, system), None
    except MetricsUnavailable as exc:
        return {}, str(exc)


def _judged_members(result: np.ndarray, system: System) -> tuple[dict[str, object], str | None]:
    """The figures of each of several bodies (:mod:`simuun.groups`) as ``{"bodies": {name:
    figures}}``, and why those of any are missing."""
    bodies: dict[str, object] = {}
    notes = []
    for member, roles in Roles.members(system).items():
        try:
            bodies[member] = summary(result, system, roles)
        except MetricsUnavailable as exc:
            bodies[member] = {}
            notes.append(f"{member}: {exc}")
    return {"bodies": bodies}, "; ".join(notes) or None


def _lines(figures: dict[str, object]) -> list[str]:
    """The figures as text, one line per kind; those of several bodies under each one's name."""
    lines = []
    for member, own in figures.get("bodies", {}).items():
        lines += [f"{member}:"] + ["  " + line for line in _lines(own)]
    if "U" in figures:
        lines += [f"U     = {figures['U']:+.5f} m/s   (mean swimming velocity; > 0: opposite to the wave)",
                  f"V     = {figures['V']:.5f} m/s    (wave speed f w, w = {figures['wavelength']:.4g} m)",
                  f"|U/V| = {figures['efficiency']:.5f}"]
    if "lateral_velocity" in figures:
        lines += [f"lateral velocity = {figures['lateral_velocity']:+.5f} m/s   (sideways; > 0: to the body's left)",
                  f"axial velocity   = {figures['axial_velocity']:+.5f} m/s   (along the body; > 0: towards the head)"]
    if "heading_rate" in figures:
        lines.append(f"heading rate = {figures['heading_rate']:+.3e} rad/s")
    if "drift_speed" in figures:
        lines.append(f"drift speed  = {figures['drift_speed']:.3e} m/s   (of the middle of the body)")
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


def _report(summary: dict, args, lines: list[str], note: str | None = None) -> None:
    """Print the summary (JSON or lines); ``note`` says why figures are missing."""
    if args.json:
        print(json.dumps({**summary, "note": note} if note else summary))
    else:
        print("\n".join(lines + ([f"note: {note}"] if note else [])))


def _files(args, *names: str) -> str:
    """``results: a.csv   system: a.ssp ...`` for the files ``args`` names that were given."""
    labels = {"out": "results", "plot": "plot", "ssp": "system", "animation": "animation"}
    return "   ".join(f"{labels[n]}: {getattr(args, n)}" for n in names if getattr(args, n, None) is not None)


def cmd_build(args) -> int:
    if args.links < 2:
        raise SimuunError(f"--links must be at least 2, got {args.links}")
    actuations = ACTUATIONS if args.actuation == "both" else (args.actuation,)
    parapodia: tuple[int, ...] = ()
    if args.parapodia is not None:
        if args.actuation == "torque":
            raise SimuunError("--parapodia needs --actuation prescribed: appendages move by prescribed joint "
                              "motion only")
        actuations, parapodia = ("prescribed",), tuple(args.parapodia) or tuple(range(1, args.links + 1))
    try:
        built = build_fmus(args.links, args.out, args.kinds, actuations, tuple(args.sensors), parapodia)
    except BuildError as exc:
        raise SimuunError(str(exc)) from None
    for spec, path in built.items():
        print(f"{spec.kind:11s} {path}")
    return 0


def _links(args) -> dict[str, object]:
    """The body's link options given, as fields of a swimmer or crawler."""
    if args.links is not None and args.links < 2:
        raise SimuunError(f"--links must be at least 2, got {args.links}")
    return {k: v for k, v in dict(n_links=args.links, link_length=args.link_length,
                                  link_mass=args.link_mass).items() if v is not None}


def _amplitude(args) -> dict[str, object]:
    """``--amplitude`` if given, in radians: one for every joint, or one per joint."""
    if args.amplitude is None:
        return {}
    amplitudes = tuple(math.radians(a) for a in args.amplitude)
    return {"amplitude": amplitudes[0] if len(amplitudes) == 1 else amplitudes}


def _gait(args) -> dict[str, object]:
    """The explicit gait's options given, in radians, as fields of a swimmer or crawler."""
    angles = {k: math.radians(getattr(args, k)) for k in ("phase_lag", "offset") if getattr(args, k) is not None}
    return {**angles, **_amplitude(args), **{field: v for field, option in (("frequency", "frequency"), ("law", "gait"))
                         if (v := getattr(args, option)) is not None}}


def _swimmer(args) -> Swimmer | CpgSwimmer:
    """The swimmer the ``swim`` options describe (over a ``--preset``); options of the other
    control are refused."""
    body = {**_links(args), **_drag(args), **({} if args.coupling is None else {"coupling": args.coupling})}
    cpg_options = {"tonic_left": args.tonic_left, "tonic_right": args.tonic_right, "config": args.cpg_config}
    gait_options = {k: getattr(args, k) for k in ("gait", "amplitude", "frequency", "phase_lag", "offset")}
    parapodia = parapodia_options(args, args.links or (Swimmer.eel().n_links if args.preset else Body.n_links))
    if args.control == "cpg":
        if parapodia:
            raise SimuunError("--parapodia needs the explicit gait: appendages move by prescribed joint motion, "
                              "and --control cpg drives joint torques")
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
    gait = _gait(args)
    if args.preset is not None:
        return Swimmer.eel(PRESETS[args.preset], **body, **gait, **parapodia)
    return Swimmer(**body, **gait, **parapodia)


def swim_setup(args, workdir: Path) -> tuple[System, MasterSettings]:
    """The system and master settings ``simuun swim`` runs with these options."""
    swimmer = _swimmer(args)
    settings = _settings(args, swimmer.settings().as_dict())
    if isinstance(swimmer, CpgSwimmer) and swimmer.coupling == "embedded" and settings.algorithm != "gauss-seidel":
        # the body takes its inputs as those of the step's end: what the CPG reached first
        raise SimuunError("the CPG swimmer carrying its fluid steps its body after the CPG: --algorithm "
                          f"{settings.algorithm} needs --coupling separate")
    if settings.adaptive and swimmer.coupling == "embedded" and args.predict is None:
        # every input would be predicted, the joint references held constant: the smallest steps
        raise SimuunError("--adaptive sets the step from the error of the predicted inputs, and with the drag in "
                          "the body (--coupling embedded) there are none to predict: add --coupling separate")
    return swimmer.system(args.fmu_dir or _cache_dir()), settings


def cmd_swim(args) -> int:
    return _locomote(args, *swim_setup(args, Path.cwd()), Path("swim.csv"), {"--cpg-config": args.cpg_config})


def crawl_setup(args, workdir: Path) -> tuple[System, MasterSettings]:
    """The system and master settings ``simuun crawl`` runs with these options."""
    friction = {name: getattr(args, name) for name, *_ in PARAMETERS if getattr(args, name) is not None}
    try:
        law = GroundFriction(**friction)
    except CoefficientError as exc:   # a bad coefficient named by its option
        raise SimuunError(str(exc).replace(exc.name, "--" + exc.name.replace("_", "-"), 1)) from None
    links = _links(args)
    parapodia = parapodia_options(args, links.get("n_links", Crawler.n_links))
    crawler = Crawler(friction=law, coupling=args.coupling, **links, **_gait(args), **parapodia)
    return crawler.system(args.fmu_dir or _cache_dir()), _settings(args, crawler.settings().as_dict())


def cmd_crawl(args) -> int:
    return _locomote(args, *crawl_setup(args, Path.cwd()), Path("crawl.csv"), {})


def _locomote(args, system: System, settings: MasterSettings, default_out: Path,
              read: dict[str, Path | None]) -> int:
    """Run a swimmer or crawler, write its results and figures and report its figures;
    ``read``: the files the command reads besides the FMUs, by option."""
    if args.out is None:
        args.out = default_out
    args.plot = args.plot or args.out.with_suffix(".png")
    _check_files({"--out": args.out, "--plot": args.plot, "--ssp": args.ssp, "--animation": args.animation},
                 _inputs(system, **read))
    if args.ssp is not None:
        write_ssp(system, args.ssp, settings)
    result, wall = _simulate(system, settings, args)
    figures, note = _judged(result, system)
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
    _report(report, args, lines, note)
    return 0


def run_setup(args, workdir: Path) -> tuple[System, MasterSettings]:
    """The system ``simuun run`` runs, read into ``workdir`` (keep it while the system runs)
    with the parameter set and the --set values applied, and its master settings."""
    system, stored = read_system(args.system, workdir, parameter_set=args.parameter_set)
    for assignment in args.set:
        ref, eq, value = assignment.partition("=")
        if not eq:
            raise SimuunError(f"--set '{assignment}' is not of the form component.variable=value")
        system.set(ref.strip(), value.strip())
    try:
        Roles.of(system)
        Roles.members(system)
    except SimuunError as exc:
        raise SimuunError(f"{args.system.name}: {exc}") from None
    return system, _stored_settings(args, stored)


def cmd_run(args) -> int:
    with tempfile.TemporaryDirectory(prefix="simuun_ssp_") as workdir:
        system, settings = run_setup(args, Path(workdir))
        roles = Roles.of(system)
        plots = _plots_prefix(args) if roles is not None and roles.sensors is not None else None
        parameter_file = Path(args.parameter_set or "")
        _check_files({"--out": args.out, **_figure_files(plots)},
                     _inputs(system, **{"the system": args.system,
                                        "--parameter-set": parameter_file if parameter_file.is_file() else None}))
        result, wall = _simulate(system, settings, args, scratch=Path(workdir))
        figures, note = ({}, None) if roles is None else _judged(result, system)
        if roles is None and Roles.members(system):
            figures, note = _judged_members(result, system)
        if plots is not None:
            figures.update(_draw_passage(result, system, roles, plots))
    report = {"wall_time_s": wall, "stop_time": settings.stop_time, "step": settings.step,
              "algorithm": settings.algorithm, "rows": int(len(result)), **figures}
    if args.out is not None:
        report["csv"] = str(args.out)
    lines = [f"simulated {settings.stop_time:g} s of '{system.name}' ({len(system.components)} components, "
             f"{len(system.connections)} connections) in {wall:.2f} s", *_lines(figures), _files(args, "out")]
    _report(report, args, lines, note)
    return 0


def centering_setup(args, workdir: Path) -> tuple[System, MasterSettings]:
    """The system (its set-up measured, see :meth:`Centering.calibrated`) and master
    settings ``simuun centering`` runs with these options."""
    options = {**(CENTERING_PRESETS[args.preset][args.control] if args.preset else {}), **_links(args), **_drag(args),
               **_amplitude(args)}
    options.update({k: v for k, v in {
        "walls": args.walls, "control": args.control, "solid": args.solid, "k": args.k, "window": args.window,
        "drive": args.drive, "k_psi": args.k_psi,
        "tau_psi": args.tau_psi, "range": args.range, "noise": args.noise, "seed": args.seed,
        "start_offset": args.start_offset, "stiffness": args.wall_stiffness, "damping": args.wall_damping,
        "friction": args.wall_friction, "link_width": args.link_width, "frequency": args.frequency,
        "stop_at_exit": args.stop_at_exit}.items()
        if v is not None})
    if args.angles is not None:
        options["angles"] = tuple(math.radians(a) for a in args.angles)
        options["sensor_links"] = (1,) * len(args.angles)
    fmu_dir = args.fmu_dir or _cache_dir()
    setup = Centering(**{k: v for k, v in options.items() if v is not None}).calibrated(fmu_dir)
    return setup.system(fmu_dir), _settings(args, setup.settings().as_dict())


def cmd_centering(args) -> int:
    if args.no_run and args.ssp is None:
        raise SimuunError("--no-run needs --ssp FILE")
    system, settings = centering_setup(args, Path.cwd())
    if args.out is None and not args.no_run:
        args.out = Path("centering.csv")
    walls = Path(args.walls)
    _check_files({"--out": args.out, "--ssp": args.ssp, **_figure_files(None if args.no_run else _plots_prefix(args))},
                 _inputs(system, **{"--walls": walls if walls.is_file() else None}))
    if args.ssp is not None:
        write_ssp(system, args.ssp, settings)
        if args.no_run:
            print(f"system written to {args.ssp}; run it with: simuun run {args.ssp} --out results/centering.csv")
            return 0
    result, wall = _simulate(system, settings, args)
    figures = centering_metrics(result, system).as_dict()
    figures.update(_draw_passage(result, system, Roles.of(system), _plots_prefix(args)))
    simulated = float(result["time"][-1])   # up to the exit, when the run stopped there
    report = {**figures, "wall_time_s": wall, "stop_time": settings.stop_time, "simulated": simulated,
              "csv": str(args.out)}
    lines = [f"simulated {simulated:g} s of '{system.name}' in {wall:.2f} s", *_lines(figures),
             _files(args, "out", "ssp")]
    _report(report, args, lines)
    return 0


@dataclass(frozen=True)
class Sweepable:
    """A command ``simuun sweep`` can run case by case.

    ``setup(options, workdir)`` turns the command's parsed options into the system and
    master settings the command runs (``workdir``: a scratch folder kept while the system
    runs); ``build_options`` are the options (argparse ``dest`` names) that choose the
    FMUs the system is built from, by which a sweep groups its cases to build each FMU set
    once; ``figure_options`` those that change which figures a case gives (the table's
    columns), by which a sweep groups them too.
    """

    setup: Callable[[argparse.Namespace, Path], tuple[System, MasterSettings]]
    build_options: tuple[str, ...]
    figure_options: tuple[str, ...] = ()


# What `simuun sweep` can run: a new command becomes sweepable by one entry here.
SWEEPABLE: dict[str, Sweepable] = {
    "swim": Sweepable(swim_setup, ("links", "control", "parapodia", "coupling"), ("gait",)),
    "crawl": Sweepable(crawl_setup, ("links", "coupling", "parapodia"), ("gait",)),
    "centering": Sweepable(centering_setup, ("control", "angles", "links")),
    "run": Sweepable(run_setup, ()),                  # a system file: `simuun sweep SYSTEM.ssp`
}
# options that write the files of one run, which a sweep does not take
RUN_OUTPUTS = ("out", "json", "no_progress", "ssp", "plot", "plots", "animation", "no_run")


@cache
def _parser() -> argparse.ArgumentParser:
    return parser()


def command_parser(command: str) -> argparse.ArgumentParser:
    """The parser of one command's options (``simuun COMMAND ...``)."""
    subcommands = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    return subcommands.choices[command]


def parse_command(argv: list[str]) -> argparse.Namespace:
    """``simuun ARGV``'s options; a usage fault is a :class:`UsageError` (no exit)."""
    return _parser().parse_args(argv)


def cmd_sweep(args) -> int:
    study = study_of(args.study, args.fixed)
    cases = combine([parse_vary(v) for v in args.vary], read_cases(args.cases) if args.cases else None)
    progress = _progress(args)
    with _dask_client(args.scheduler) as client:
        outcome = run_sweep(study, cases, args.out, workers=args.workers, client=client, resume=args.resume,
                            results=args.results, progress=progress)
    kept = f", {outcome.kept} kept from before" if outcome.kept else ""
    line = (f"{outcome.cases} cases: {outcome.ran} run{kept}, {outcome.failed} failed, in "
            f"{outcome.wall_time_s:.1f} s; table: {outcome.table}")
    if args.json:
        print(json.dumps(outcome.as_dict()))
    else:
        print(line)
    if outcome.failed:
        print(f"simuun: {outcome.failed} of {outcome.ran} cases failed (see the error column of {outcome.table})",
              file=sys.stderr)
        return 1
    return 0


@contextmanager
def _dask_client(address: str | None) -> Iterator[object]:
    """A ``dask.distributed.Client`` of the scheduler at ``address`` (None without one)."""
    if address is None:
        yield None
        return
    try:
        from distributed import Client
    except ImportError:
        raise SimuunError("--scheduler needs dask.distributed: pip install 'simuun[dask]'") from None
    try:
        client = Client(address, timeout=10)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SimuunError(f"cannot reach the Dask scheduler at {address} ({exc})") from None
    try:
        yield client
    finally:
        client.close()


def cmd_experiment(args) -> int:
    from .experiments import EXPERIMENTS
    names = list(EXPERIMENTS) if args.name == "all" else [args.name]
    progress = _progress(args)
    failed = 0
    with _dask_client(args.scheduler) as client:
        for name in names:
            outcome, lines = EXPERIMENTS[name](args.out, stop_time=args.stop_time, workers=args.workers,
                                               client=client, resume=args.resume, progress=progress,
                                               fmu_dir=args.fmu_dir)
            failed += outcome.failed
            print(f"{name}: {outcome.cases} cases ({outcome.failed} failed) in {outcome.wall_time_s:.1f} s")
            print("\n".join("  " + line for line in lines))
    if failed:
        print(f"simuun: {failed} cases failed (see the error columns of the tables in {args.out})", file=sys.stderr)
        return 1
    return 0


def cmd_graph(args) -> int:
    with tempfile.TemporaryDirectory(prefix="simuun_ssp_") as workdir:
        system, _ = read_system(args.system, workdir)
        _check_files({"--out": args.out}, _inputs(system, **{"the system": args.system}))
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
    try:
        # a sweep passes the options it does not take on to the command it sweeps
        args, extra = _parser().parse_known_args(argv)
        if extra and args.command != "sweep":
            _parser().error(f"unrecognized arguments: {' '.join(extra)}")
        args.fixed = extra
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    command = {"build": cmd_build, "swim": cmd_swim, "crawl": cmd_crawl, "centering": cmd_centering, "run": cmd_run,
               "graph": cmd_graph, "sweep": cmd_sweep, "experiment": cmd_experiment, "info": cmd_info,
               "plot": cmd_plot}[args.command]
    if _progress(args):
        _show_builds()
    try:
        with raising():  # SIGTERM and SIGHUP unwind like Ctrl-C: temporary folders go
            return command(args)
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except SimulationInterrupted as exc:
        _say(f"simuun: {exc}")
        return 128 + exc.signum
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        _say(f"simuun: interrupted by {signal.Signals(signum).name}")
        return 128 + signum
    except SimuunError as exc:
        print(f"simuun: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"simuun: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
