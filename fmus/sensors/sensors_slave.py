"""FMI adapter for distance sensing (:mod:`fmus.sensors.rays`) against a wall layout
(:mod:`fmus.sensors.walls`): report section 2.4, Fig. 13.

Built per number of links N and per sensor array: ``sensor_links`` holds the (1-based)
link carrying each sensor pair j = 1..P, in order; these fix the variables. Everything
else is a parameter: the walls (a layout file path, looked up in the FMU's resources
first, a bundled layout's name, or the layout itself as inline JSON; by default the bundled
``corridor``, so that the FMU runs alone), each pair's angle and range, the noise and its
seed, the whiskers' length, the links' lengths and widths (for the body's clearance).

Inputs: every link's ``x``, ``y``, ``theta`` (the body's outputs). Outputs:

- ``sensor[j].left``, ``sensor[j].right``: the distance (m) along the ray at ``+angle``
  (left, counter-clockwise) and ``-angle`` (right) from the carrying link's axis, from the
  link's centre, to the first wall; ``range`` when no wall is within range. With
  ``noise`` > 0 a Gaussian error of that standard deviation is added to every reading
  that saw a wall (clipped to [0, range]); the errors are drawn once per communication
  step from a generator seeded with ``seed``, so a run is reproducible.
- ``whisker[j].left``, ``whisker[j].right``: whisker-like contact elements along the same
  rays, ``whisker_length`` long: 1 when a wall touches the whisker, else 0.
- ``clearance``: least distance (m) between the body (each link's axis thickened by half
  its width) and any wall; ``contact``: 1 while it is <= 0; ``min_clearance`` and
  ``touched`` (1 once there was contact): the same over the whole run so far. The body
  has no contact forces, so it passes through walls; the first contact is also logged
  as a warning naming the time and the link.
- ``head_offset``: signed distance (m) of the head link's centre from the layout's midline
  (> 0 to its left; 0 when the layout has none); ``exited``: 1 once the head's centre has
  crossed the layout's exit line (stays 0 when it has none).

Sensor and whisker outputs depend directly on the pose of the link carrying them;
the clearance outputs on every link's pose.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from pythonfmu.enums import Fmi2Status

from ..slave import ArraySlave
from ..units import LINK_UNITS
from .rays import body_clearance, pair_rays, ray_distances, segment_distances, signed_polyline_distance
from .walls import load_layout


class SensorsSlave(ArraySlave):
    n_links: int = 7
    sensor_links: tuple[int, ...] = (1, 1)
    description = "Distance-sensor pairs on the links against wall segments (report section 2.4)"

    def declare_variables(self) -> None:
        n, d = self.n_links, self.declare
        pairs = range(1, len(self.sensor_links) + 1)
        d(
            "walls",
            "parameter",
            "corridor",
            "wall layout: a bundled one (corridor, bend, maze), a JSON or "
            "two-column text file (relative paths are looked up in the FMU's resources first), or the layout as "
            "inline JSON",
        )
        for j, link in zip(pairs, self.sensor_links):
            d(
                f"sensor[{j}].angle",
                "parameter",
                float(0.5 * math.pi * j / len(self.sensor_links)),
                f"pair {j} (on link {link}): aiming angle +/- from the link axis (rad)",
                unit="rad",
            )
            d(f"sensor[{j}].range", "parameter", 1.0, f"pair {j}: maximum range (m)", unit="m")
        d("noise", "parameter", 0.0, "standard deviation of the Gaussian error of each reading (m)", unit="m")
        d("seed", "parameter", 0, "seed of the noise generator")
        d("whisker_length", "parameter", 0.05, "length of the whisker contact elements (m)", unit="m")
        for i in range(1, n + 1):
            d(f"link[{i}].length", "parameter", 0.1, "link length (m), for the clearance", unit="m")
            d(f"link[{i}].width", "parameter", 0.0, "link width (m), for the clearance", unit="m")
        for i in range(1, n + 1):
            for q in ("x", "y", "theta"):
                d(f"link[{i}].{q}", "input", 0.0, f"link centre {q} (world frame)", unit=LINK_UNITS[q])
        # a pair sees from the link carrying it; the clearance is the whole body's
        carrier = {j: [f"link[{link}].{q}" for q in ("x", "y", "theta")] for j, link in zip(pairs, self.sensor_links)}
        for j in pairs:
            for side, sign in (("left", "+"), ("right", "-")):
                d(
                    f"sensor[{j}].{side}",
                    "output",
                    0.0,
                    f"pair {j}: distance seen at {sign}angle (m)",
                    unit="m",
                    depends_on=carrier[j],
                )
        for j in pairs:
            for side in ("left", "right"):
                d(
                    f"whisker[{j}].{side}",
                    "output",
                    0.0,
                    f"pair {j}: 1 when the {side} whisker touches a wall",
                    unit="1",
                    depends_on=carrier[j],
                )
        body = self.inputs()  # every link's pose
        d(
            "clearance",
            "output",
            0.0,
            "least distance between the body and a wall (m); <= 0: contact",
            unit="m",
            depends_on=body,
        )
        d("contact", "output", 0.0, "1 while the body touches a wall", unit="1", depends_on=body)
        d("min_clearance", "output", 0.0, "least clearance so far (m)", unit="m", depends_on=body)
        d("touched", "output", 0.0, "1 once the body has touched a wall", unit="1", depends_on=body)
        head = ["link[1].x", "link[1].y"]
        d(
            "head_offset",
            "output",
            0.0,
            "signed distance of the head's centre from the midline (m), > 0: left",
            unit="m",
            depends_on=head,
        )
        d("exited", "output", 0.0, "1 once the head's centre has crossed the exit line", unit="1", depends_on=head)
        links = range(1, n + 1)
        self._vr_pose = [self.vrs([f"link[{i}].{q}" for i in links]) for q in ("x", "y", "theta")]
        self._vr_sensors = self.vrs([f"sensor[{j}].{s}" for s in ("left", "right") for j in pairs])
        self._vr_whiskers = self.vrs([f"whisker[{j}].{s}" for s in ("left", "right") for j in pairs])
        self._vr_clear = self.vrs(["clearance", "contact", "min_clearance", "touched", "head_offset", "exited"])

    def start(self) -> None:
        n, pairs = self.n_links, range(1, len(self.sensor_links) + 1)  # FmuSpec checked the links
        # this FMU's own copy of the layouts: a copy imported earlier in the process may
        # have come from another FMU's extraction folder, long deleted
        layouts = Path(self.resources, *__package__.split(".")) / "layouts"
        self.layout = load_layout(str(self.value("walls")), base=self.resources, layouts=layouts)
        self.segments = self.layout.segments
        self.links = np.array(self.sensor_links, dtype=int) - 1
        self.angles = np.array([self.value(f"sensor[{j}].angle") for j in pairs], dtype=float)
        self.ranges = np.array([self.value(f"sensor[{j}].range") for j in pairs], dtype=float)
        self.lengths = np.array([self.value(f"link[{i}].length") for i in range(1, n + 1)], dtype=float)
        self.widths = np.array([self.value(f"link[{i}].width") for i in range(1, n + 1)], dtype=float)
        self.sigma = float(self.value("noise"))
        self.whisker = float(self.value("whisker_length"))
        for label, values in (("angle", self.angles), ("range", self.ranges)):
            if not np.all(np.isfinite(values)):
                raise ValueError(f"sensor {label}s must be finite numbers, got {values.tolist()}")
        if not np.all(self.ranges > 0):
            raise ValueError(f"sensor ranges must be positive, got {self.ranges.tolist()}")
        if not np.all(self.lengths > 0) or not np.all(self.widths >= 0):
            raise ValueError("link lengths must be positive and widths non-negative")
        if not self.sigma >= 0 or not math.isfinite(self.sigma):
            raise ValueError(f"noise must be a non-negative number (m), got {self.sigma}")
        if not self.whisker >= 0 or not math.isfinite(self.whisker):
            raise ValueError(f"whisker_length must be a non-negative number (m), got {self.whisker}")
        self.rng = np.random.default_rng(int(self.value("seed")))
        self.errors = self._draw()
        self.min_clearance = math.inf  # <= 0 once the body has touched a wall
        self.exited = False
        self.head: np.ndarray | None = None  # the head's centre at the start of the last step
        self.cached: tuple[float, int] | None = None  # (clearance, link) for the current inputs

    def _draw(self) -> np.ndarray:
        if self.sigma == 0:
            return np.zeros(2 * len(self.links))
        return self.sigma * self.rng.standard_normal(2 * len(self.links))

    def _pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return tuple(self.real[vr] for vr in self._vr_pose)

    def inputs_set(self, vrs: np.ndarray) -> None:
        self.cached = None

    def _clearance(self) -> tuple[float, int]:
        if self.cached is None:  # the pose is an input: one computation serves outputs and step
            x, y, theta = self._pose()
            self.cached = body_clearance(x, y, theta, self.lengths, self.widths, self.segments)
        return self.cached

    def _head(self) -> np.ndarray:
        x, y, _ = self._pose()
        return np.array([x[0], y[0]])

    def advance(self, t: float, h: float) -> None:
        clearance, link = self._clearance()  # the pose at t, before the step
        self._note(clearance, link, t)
        head = self._head()
        if self.layout.exit is not None and self.head is not None and not self.exited:
            path = np.concatenate((self.head, head))
            self.exited = bool(segment_distances(path, self.layout.exit.reshape(1, 4))[0, 0] == 0.0)
        self.head = head
        self.errors = self._draw()

    def _note(self, clearance: float, link: int, t: float) -> None:
        if clearance <= 0 < self.min_clearance:  # the first contact
            self.log(
                f"{self.instance_name}: the body touches a wall at t={t:g} s (link {link + 1}); "
                "it has no contact forces and passes through",
                Fmi2Status.warning,
            )
        self.min_clearance = min(self.min_clearance, clearance)

    def compute_outputs(self) -> None:
        x, y, theta = self._pose()
        origins, left, right = pair_rays(x, y, theta, self.links, self.angles)
        raw = ray_distances(np.vstack((origins, origins)), np.vstack((left, right)), self.segments, np.inf)
        ranges = np.concatenate((self.ranges, self.ranges))
        # the errors are zero without noise, and a wall seen lies within [0, range)
        readings = np.where(raw < ranges, np.clip(raw + self.errors, 0.0, ranges), ranges)
        self.publish(self._vr_sensors, readings)
        self.publish(self._vr_whiskers, (raw <= self.whisker).astype(float))
        clearance, _ = self._clearance()
        low = min(self.min_clearance, clearance)
        offset = 0.0 if self.layout.midline is None else signed_polyline_distance(self._head(), self.layout.midline)
        self.publish(
            self._vr_clear,
            np.array([clearance, float(clearance <= 0), low, float(low <= 0), offset, float(self.exited)]),
        )

    def save_state(self) -> Any:
        return {
            "rng": self.rng.bit_generator.state,
            "errors": self.errors.copy(),
            "min_clearance": self.min_clearance,
            "exited": self.exited,
            "head": None if self.head is None else self.head.copy(),
        }

    def restore_state(self, state: Any) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.errors = state["errors"].copy()
        self.min_clearance, self.exited = state["min_clearance"], state["exited"]
        self.head = None if state["head"] is None else state["head"].copy()
        self.cached = None
