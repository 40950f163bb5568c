"""Neural CPG: a chain of segmental oscillators of leaky-integrator neurons (report 3.2.2).

The report builds its neural shape control on the lamprey CPG models of Ekeberg and
Grillner ([14]; Ekeberg, Biol. Cybern. 69:363-374, 1993) as reused by Ijspeert ([10];
Biol. Cybern. 85:331-348, 2001): a chain of identical segmental oscillators, each made
of two mirrored hemisegments that oscillate through mutual inhibition (Figs. 6-7).

Every hemisegment holds one neuron of each type: E (excitatory interneuron), C (crossed
inhibitory interneuron), L (lateral inhibitory interneuron) and M (motoneuron). Each
neuron is Ekeberg's non-spiking leaky integrator with three states::

    tau_D dxi+/dt = sum_{j exc} w_j u_j + w_T I - xi+   (excitatory synapses, tonic input)
    tau_D dxi-/dt = sum_{j inh} |w_j| u_j - xi-         (inhibitory synapses)
    tau_A dA/dt   = u - A                               (adaptation)
    u = max(0, 1 - exp((Theta - xi+) Gamma) - xi- - mu A)

with Theta, Gamma, tau_D, mu, tau_A set per neuron type. The tonic (non-oscillating)
input I of each side (the report's I_L, I_R of 3.2.2 and eq. 4, nominally 1) enters every
neuron of that side as an external excitatory input with a weight w_T per neuron type,
in the role of Ekeberg's brainstem input.

Weights, their reach up (towards segment 1, the head) and down the chain, time
constants, thresholds and gains, and which segment drives which joint come from a
configuration (:mod:`fmus.cpg.lamprey` holds the default; :func:`load_config` reads a
JSON file of the same form). :meth:`Network.integrate` steps the ODE by Dormand-Prince,
through the compiled kernel ``neural_kernel.c`` where the FMU carries it
(:mod:`fmus.kernels`). Physics only: no FMI here.
"""

from __future__ import annotations

import ctypes
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csr_matrix

from ..files import describe, read_text
from ..integrate import StepFailure, dopri5
from ..kernels import load_kernel

NEURON_TYPES = ("E", "C", "L", "M")
SIDES = ("left", "right")
NEURON_KEYS = ("theta", "gamma", "tau_d", "mu", "tau_a")
CONNECTION_KEYS = ("from", "to", "side", "weight", "up", "down")
CONFIG_KEYS = ("segments", "neurons", "tonic", "connections", "joint_segments")
MAX_SEGMENTS = 200  # the weights are dense: 128 doubles per segment squared (41 MB here)
MAX_CONFIG_BYTES = 1_000_000  # the report's set-up takes 3 kB
_MAX_EXPONENT = 50.0  # exp((Theta - xi+) Gamma) beyond this gives u = 0 anyway


class CpgConfigError(ValueError):
    """A configuration that cannot describe a CPG; the message names the key and the fault."""


@dataclass(frozen=True)
class NeuronType:
    """Ekeberg's neuron constants: threshold Theta, gain Gamma, synaptic time constant
    tau_D (s), adaptation strength mu and adaptation time constant tau_A (s)."""

    theta: float
    gamma: float
    tau_d: float
    mu: float
    tau_a: float


@dataclass(frozen=True)
class Connection:
    """Synapses from every ``source`` neuron to the ``target`` neurons on the same or the
    opposite side, in the segments from ``up`` above (towards the head) to ``down``
    below; a positive weight excites, a negative one inhibits."""

    source: str
    target: str
    side: str
    weight: float
    up: int
    down: int


@dataclass(frozen=True)
class CpgConfig:
    segments: int
    neurons: dict[str, NeuronType]
    tonic: dict[str, float]  # weight of the side's tonic input onto each type
    connections: tuple[Connection, ...]
    joint_segments: tuple[int, ...] | str  # 1-based segment per joint, or "even"

    def joint_map(self, n_joints: int) -> tuple[int, ...]:
        """The segment (1-based) whose motoneurons drive each of ``n_joints`` joints.

        ``"even"`` spaces the joints every ``segments // n_joints`` segments, centred on
        the chain: for 20 segments and the 6 joints of the 7-link body, every third
        segment, 3, 6, ..., 18 (report 3.2.2).
        """
        if n_joints < 1:
            raise CpgConfigError(f"cpg config: a body needs at least one joint, got {n_joints}")
        if self.joint_segments == "even":
            spacing = self.segments // n_joints
            if spacing < 1:
                raise CpgConfigError(f"cpg config: {self.segments} segments cannot drive {n_joints} joints")
            offset = (self.segments - spacing * n_joints) // 2 + (spacing + 1) // 2
            return tuple(offset + spacing * j for j in range(n_joints))
        if len(self.joint_segments) != n_joints:
            raise CpgConfigError(
                f"cpg config: joint_segments lists {len(self.joint_segments)} segments but the body "
                f'has {n_joints} joints (give one segment per joint, or "even")'
            )
        assert not isinstance(self.joint_segments, str)  # "even" is the only word it takes
        return self.joint_segments


# -- reading and checking a configuration ------------------------------------------------


def _fail(key: str, fault: str) -> CpgConfigError:
    return CpgConfigError(f"cpg config: {key} {fault}")


def _number(data: dict, key: str, where: str, positive: bool = False, non_negative: bool = False) -> float:
    if key not in data:
        raise _fail(f"{where}{key}", "is missing")
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(f"{where}{key}", f"must be a number, got {describe(value)}")
    if positive and not value > 0:
        raise _fail(f"{where}{key}", f"must be positive, got {value!r}")
    if non_negative and not value >= 0:
        raise _fail(f"{where}{key}", f"must be non-negative, got {value!r}")
    return float(value)


def _integer(data: dict, key: str, where: str, minimum: int, maximum: int | None = None) -> int:
    if key not in data:
        raise _fail(f"{where}{key}", "is missing")
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(f"{where}{key}", f"must be a whole number, got {describe(value)}")
    if value < minimum:
        raise _fail(f"{where}{key}", f"must be at least {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        raise _fail(f"{where}{key}", f"must be at most {maximum}, got {value!r}")
    return value


def _object(value: Any, key: str) -> dict:
    if value is None:
        raise _fail(key, "is missing")
    if not isinstance(value, dict):
        raise _fail(key, f"must be an object, got {describe(value)}")
    return value


def _only(data: dict, allowed: tuple[str, ...], where: str) -> None:
    for key in data:
        if key not in allowed:
            raise _fail(f"{where}{key}", f"is not a known key (known: {', '.join(allowed)})")


def _choice(data: dict, key: str, where: str, choices: tuple[str, ...]) -> str:
    if key not in data:
        raise _fail(f"{where}{key}", "is missing")
    value = data[key]
    if value not in choices:
        raise _fail(f"{where}{key}", f"must be one of {', '.join(choices)}, got {describe(value)}")
    return value


def parse_config(data: Any) -> CpgConfig:
    """Check a configuration (the parsed JSON) and return it; errors name the key."""
    data = _object(data, "the top level")
    _only(data, CONFIG_KEYS, "")
    segments = _integer(data, "segments", "", 1, MAX_SEGMENTS)
    neurons_data = _object(data.get("neurons"), "neurons")
    neurons = {}
    for name in NEURON_TYPES:
        if name not in neurons_data:
            raise _fail(f"neurons.{name}", "is missing")
        entry = _object(neurons_data[name], f"neurons.{name}")
        _only(entry, NEURON_KEYS, f"neurons.{name}.")
        where = f"neurons.{name}."
        neurons[name] = NeuronType(
            theta=_number(entry, "theta", where),
            gamma=_number(entry, "gamma", where, positive=True),
            tau_d=_number(entry, "tau_d", where, positive=True),
            mu=_number(entry, "mu", where, non_negative=True),
            tau_a=_number(entry, "tau_a", where, positive=True),
        )
    _only(neurons_data, NEURON_TYPES, "neurons.")
    tonic_data = _object(data.get("tonic"), "tonic")
    _only(tonic_data, NEURON_TYPES, "tonic.")
    tonic = {name: _number(tonic_data, name, "tonic.", non_negative=True) for name in NEURON_TYPES}
    if "connections" not in data:
        raise _fail("connections", "is missing")
    if not isinstance(data["connections"], list):
        raise _fail("connections", f"must be a list, got {describe(data['connections'])}")
    connections = []
    for k, entry in enumerate(data["connections"]):
        where = f"connections[{k}]."
        entry = _object(entry, f"connections[{k}]")
        _only(entry, CONNECTION_KEYS, where)
        connections.append(
            Connection(
                source=_choice(entry, "from", where, NEURON_TYPES),
                target=_choice(entry, "to", where, NEURON_TYPES),
                side=_choice(entry, "side", where, ("same", "opposite")),
                weight=_number(entry, "weight", where),
                up=_integer(entry, "up", where, 0) if "up" in entry else 0,
                down=_integer(entry, "down", where, 0) if "down" in entry else 0,
            )
        )
    joints = data.get("joint_segments", "even")
    if joints != "even":
        if not isinstance(joints, list) or not joints:
            raise _fail("joint_segments", f'must be "even" or a list of segment numbers, got {describe(joints)}')
        for k, seg in enumerate(joints):
            if isinstance(seg, bool) or not isinstance(seg, int) or not 1 <= seg <= segments:
                raise _fail(
                    f"joint_segments[{k}]", f"must be a segment number from 1 to {segments}, got {describe(seg)}"
                )
        joints = tuple(joints)
    return CpgConfig(segments, neurons, tonic, tuple(connections), joints)


def load_config(path: str | Path | None = None) -> CpgConfig:
    """The configuration in the JSON file ``path``; ``None`` or ``""``: the default
    (:data:`fmus.cpg.lamprey.DEFAULT_CONFIG`)."""
    if path is None or str(path) == "":
        from .lamprey import DEFAULT_CONFIG

        return parse_config(DEFAULT_CONFIG)
    text = read_text(path, f"cpg config {str(path)!r}", MAX_CONFIG_BYTES, CpgConfigError)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:  # its message gives the position, not the text
        raise CpgConfigError(f"cpg config {str(path)!r}: not valid JSON: {exc}") from None
    try:
        return parse_config(data)
    except CpgConfigError as exc:
        raise CpgConfigError(f"{exc} (in {str(path)!r})") from None


# -- the network ---------------------------------------------------------------------------


def compiled_kernel(library: ctypes.CDLL | None) -> ctypes.CDLL | None:
    """``library`` (``neural_kernel.c`` compiled) with its functions' argument types set:
    arrays by address (numpy's checked pointer types cost more than the kernel's work)."""
    if library is not None:
        library.neural_dopri5.argtypes = [
            ctypes.c_int,
            *[ctypes.c_void_p] * 9,
            ctypes.c_double,
            ctypes.c_double,
            ctypes.c_double,
            ctypes.c_double,
            ctypes.POINTER(ctypes.c_double),
            ctypes.c_int,
            ctypes.c_void_p,
            ctypes.POINTER(ctypes.c_int),
        ]
        library.neural_dopri5.restype = ctypes.c_int
    return library


# the kernel compiled beside this module (inside an FMU), or None, loaded with the module: a
# later FMU instance in the same process runs this module from the resources the first one
# unpacked, which its run may have removed by then
NEURAL_KERNEL = compiled_kernel(load_kernel(__file__, "neural_kernel"))


class Network:
    """The neurons of a configuration as arrays, and the right-hand side of their ODE.

    Neuron ``(segment k, side s, type t)`` (all 0-based) has index ``(2 k + s) 4 + t``;
    the state is ``y = (xi+, xi-, A)``, each of one value per neuron. ``kernel``: the
    compiled ``neural_kernel.c`` (:func:`compiled_kernel`, :data:`NEURAL_KERNEL`) that
    :meth:`integrate` calls; None: numpy only.
    """

    def __init__(self, config: CpgConfig, kernel: ctypes.CDLL | None = None):
        self.config = config
        n_seg = config.segments
        self.n_neurons = n = n_seg * len(SIDES) * len(NEURON_TYPES)
        types = [config.neurons[t] for t in NEURON_TYPES]
        per_type = {key: np.array([getattr(t, key) for t in types]) for key in NEURON_KEYS}
        tiled = {key: np.tile(v, n_seg * len(SIDES)) for key, v in per_type.items()}
        self.theta, self.gamma, self.mu = tiled["theta"], tiled["gamma"], tiled["mu"]
        self.tau_d, self.tau_a = tiled["tau_d"], tiled["tau_a"]
        w = np.zeros((2 * n, n))  # rows: excitatory inputs of every neuron, then inhibitory
        for c in config.connections:
            t_src, t_dst = NEURON_TYPES.index(c.source), NEURON_TYPES.index(c.target)
            row = 0 if c.weight >= 0 else n
            for k in range(n_seg):
                # only the segments there are: a reach beyond the chain's ends adds nothing
                for j in range(max(k - c.up, 0), min(k + c.down, n_seg - 1) + 1):
                    for s in range(len(SIDES)):
                        s_dst = s if c.side == "same" else 1 - s
                        w[row + self.index(j, s_dst, t_dst), self.index(k, s, t_src)] += abs(c.weight)
        self.weights = w
        self._sparse_weights = csr_matrix(w)
        self.kernel = kernel
        self._rate = 1.0 / np.concatenate((self.tau_d, self.tau_d, self.tau_a))
        if kernel is not None:
            sparse = self._sparse_weights
            # what the kernel reads and writes, kept alive here and passed by address
            self._tonic: tuple[float, float] | None = None
            self._y, self._external_now = np.empty(self.n_states), np.empty(2 * n)
            self._buffers = (
                np.ascontiguousarray(self.theta, dtype=float),
                np.ascontiguousarray(self.gamma, dtype=float),
                np.ascontiguousarray(self.mu, dtype=float),
                self._rate,
                self._external_now,
                sparse.indptr.astype(np.intc),
                sparse.indices.astype(np.intc),
                np.ascontiguousarray(sparse.data, dtype=float),
                self._y,
                np.empty(10 * self.n_states + n),
            )
            self._addresses = [b.ctypes.data for b in self._buffers]
            self._h, self._steps = ctypes.c_double(), ctypes.c_int()
        self.drive = np.zeros((n, len(SIDES)))  # tonic weight of each side's input on each neuron
        for k in range(n_seg):
            for s in range(len(SIDES)):
                for t, name in enumerate(NEURON_TYPES):
                    self.drive[self.index(k, s, t), s] = config.tonic[name]
        self.motoneurons = np.array(
            [[self.index(k, s, NEURON_TYPES.index("M")) for s in range(len(SIDES))] for k in range(n_seg)]
        )  # (segments, 2): left, right

    @staticmethod
    def index(segment: int, side: int, neuron_type: int) -> int:
        return (2 * segment + side) * len(NEURON_TYPES) + neuron_type

    @property
    def n_states(self) -> int:
        return 3 * self.n_neurons

    def output(self, y: NDArray) -> NDArray:
        """Every neuron's activity u from the state (Ekeberg's output function)."""
        n = self.n_neurons
        arg = (self.theta - y[:n]) * self.gamma
        np.minimum(arg, _MAX_EXPONENT, out=arg)
        u = 1.0 - np.exp(arg, out=arg) - y[n : 2 * n] - self.mu * y[2 * n :]
        return np.maximum(u, 0.0, out=u)

    def motoneuron_output(self, y: NDArray) -> NDArray:
        """(segments, 2) left and right motoneuron activities."""
        return self.output(y)[self.motoneurons]

    def field(self, tonic: ArrayLike) -> Callable[[float, NDArray], NDArray]:
        """The right-hand side ``f(t, y)`` of the neural ODE for the tonic inputs
        ``tonic = (I_left, I_right)`` held constant."""
        external = self._external(tonic)
        weights, output, rate = self._sparse_weights, self.output, self._rate

        def rhs(t: float, y: NDArray) -> NDArray:
            u = output(y)
            synaptic = weights @ u
            synaptic += external
            return (np.concatenate((synaptic, u)) - y) * rate

        return rhs

    def _external(self, tonic: ArrayLike) -> NDArray:
        """The tonic inputs' share of every excitatory and inhibitory sum (2 n)."""
        external = np.zeros(2 * self.n_neurons)
        external[: self.n_neurons] = self.drive @ np.asarray(tonic, dtype=float)
        return external

    def integrate(
        self,
        tonic: NDArray | Sequence[float],
        t0: float,
        y0: NDArray,
        t1: float,
        rtol: float,
        atol: float,
        h: float | None = None,
        max_steps: int = 100_000,
    ) -> tuple[NDArray, float]:
        """The state at ``t1`` from ``y0`` at ``t0`` with the tonic inputs held, and the step
        to try next: :func:`fmus.integrate.dopri5` on :meth:`field` (``h`` as there), the
        same method, control and equations in one call to the kernel where there is one."""
        if self.kernel is None:
            y1, h_next, _ = dopri5(self.field(tonic), t0, y0, t1, rtol, atol, h, max_steps)
            return y1, h_next
        drive = (float(tonic[0]), float(tonic[1]))
        if drive != self._tonic:
            self._external_now[:] = self._external(drive)
            self._tonic = drive
        self._y[:] = y0
        self._h.value = h or 0.0
        a = self._addresses
        status = self.kernel.neural_dopri5(
            self.n_neurons, *a[:8], a[8], t0, t1, rtol, atol, self._h, max_steps, a[9], self._steps
        )
        if status == 1:
            raise StepFailure(f"more than {max_steps} steps between t={t0:.6g} and t={t1:.6g}")
        if status == 2:
            raise StepFailure(f"step size underflow between t={t0:.6g} and t={t1:.6g}")
        return self._y.copy(), self._h.value

    def initial_state(self, left_bias: float = 0.1) -> NDArray:
        """Rest, with the left excitatory states raised by ``left_bias``.

        The perfectly symmetric state of a symmetric network is an equilibrium (unstable
        when the network oscillates); the bias breaks the symmetry so that the
        oscillation starts at once, left side first.
        """
        y = np.zeros(self.n_states)
        for k in range(self.config.segments):
            for t in range(len(NEURON_TYPES)):
                y[self.index(k, 0, t)] = left_bias
        return y
