"""FMI adapter for the environment of a body between solid walls: the fluid drag of eq. 1
(:mod:`.fluid`) plus the wall contact of :mod:`.contact`, from the same link inputs.

Why one FMU: both act on the links' poses and velocities and go back to the body's
``link[i].fx``/``fy``/``torque`` inputs, which take one source each; and the contact is a
coupling as stiff as the drag, held over a communication step like it (see
:mod:`.contact` for the form that keeps it stable at the closed loop's step).

Parameters: the drag's (``lambda_t``, ``lambda_n``, ``distributed``, per-link scales and
lengths); ``walls`` (a layout as for the sensors FMU: inline JSON, a file, or a bundled
layout's name; empty: no walls, the drag alone); ``stiffness`` k (N/m), ``damping`` c
(N s/m), ``friction`` mu (wall friction coefficient); per link its ``width`` (the capsule's
diameter) and ``mass``; ``contact_mass_fraction``: each contact's mass m_c as a fraction
of the link's own effective mass at the contact (:meth:`.contact.WallContact.effective_masses`);
``step``: the communication step assumed before the first step (later, the last step's).

Inputs: every link's ``x``, ``y``, ``theta``, ``vx``, ``vy``, ``omega``. Outputs: per link
``fx``, ``fy``, ``torque`` (drag plus contact, to the body), ``contact_fx``, ``contact_fy``
(the contact's share) and ``contacts`` (wall segments it overlaps); ``contacts`` (all
links), ``contact_force`` (N, the sum of the contact forces' magnitudes) and ``overlap``
(m, the deepest overlap). Each link's outputs depend on its own inputs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..sensors.walls import load_layout
from ..slave import ENVIRONMENT_INPUTS, ArraySlave
from .contact import WallContact, continued_ends
from .fluid import FluidDrag

INPUTS = ("x", "y", *ENVIRONMENT_INPUTS)  # walls need the links' positions too


class EnvironmentSlave(FluidDrag, ArraySlave):
    n_links: int = 7
    description = "Fluid drag (report eq. 1) and penalty contact with solid walls on each link"

    def declare_variables(self) -> None:
        n, d = self.n_links, self.declare
        self.declare_drag()
        d(
            "walls",
            "parameter",
            "",
            "wall layout: inline JSON, a JSON or two-column text file, or a bundled "
            "layout's name (as the sensors FMU takes it); empty: no walls",
        )
        d("stiffness", "parameter", 1.0e4, "contact stiffness k (N/m)", unit="N/m")
        d("damping", "parameter", 10.0, "contact damping c (N s/m)", unit="N.s/m")
        d("friction", "parameter", 0.3, "wall friction coefficient mu", unit="1")
        d(
            "contact_mass_fraction",
            "parameter",
            0.5,
            "each contact's mass m_c as a fraction of the link's own "
            "effective mass at the contact point: a lower bound of the mass the contact meets",
            unit="1",
        )
        d(
            "step",
            "parameter",
            0.01,
            "communication step (s) the contact force is held over, before the first step; then the last step's",
            unit="s",
        )
        for i in range(1, n + 1):
            d(f"link[{i}].width", "parameter", 0.03, "link width (m): the contact capsule's diameter", unit="m")
            d(f"link[{i}].mass", "parameter", 0.1, "link mass (kg), for the contact mass", unit="kg")
        self._vr_pose, self._vr_out = self.declare_link_environment("drag plus contact", INPUTS)
        for i in range(1, n + 1):
            own = [f"link[{i}].{q}" for q in INPUTS]
            for q in ("fx", "fy"):
                d(
                    f"link[{i}].contact_{q}",
                    "output",
                    0.0,
                    f"contact force {q[1]} on the link (N)",
                    unit="N",
                    depends_on=own,
                )
            d(
                f"link[{i}].contacts",
                "output",
                0.0,
                "number of wall segments the link overlaps",
                unit="1",
                depends_on=own,
            )
        body = self.inputs()
        d("contacts", "output", 0.0, "number of link-wall contacts", unit="1", depends_on=body)
        d("contact_force", "output", 0.0, "sum of the magnitudes of the contact forces (N)", unit="N", depends_on=body)
        d("overlap", "output", 0.0, "deepest overlap of a link with a wall (m)", unit="m", depends_on=body)
        links = range(1, n + 1)
        self._vr_contact = self.vrs([f"link[{i}].{q}" for i in links for q in ("contact_fx", "contact_fy", "contacts")])
        self._vr_total = self.vrs(["contacts", "contact_force", "overlap"])
        self._vr_width = self.vrs([f"link[{i}].width" for i in links])
        self._vr_mass = self.vrs([f"link[{i}].mass" for i in links])

    def start(self) -> None:
        self.check_drag()
        widths, masses = self.real[self._vr_width], self.real[self._vr_mass]
        values = {
            name: float(self.value(name))
            for name in ("stiffness", "damping", "friction", "contact_mass_fraction", "step")
        }
        if not all(np.isfinite(v) and v >= 0 for v in values.values()):
            raise ValueError(
                f"stiffness, damping, friction and the contact mass fraction must be non-negative, got {values}"
            )
        if not (values["step"] > 0 and values["contact_mass_fraction"] > 0):
            raise ValueError("step and contact_mass_fraction must be positive")
        if not (np.all(widths >= 0) and np.all(masses > 0)):
            raise ValueError("link widths must be non-negative and masses positive")
        self.step = values["step"]
        self.contact = None
        walls = str(self.value("walls"))
        if walls.strip():
            layouts = Path(self.resources, *__package__.split(".")[:-1], "sensors", "layouts")
            layout = load_layout(walls, base=self.resources, layouts=layouts)
            self.contact = WallContact(
                layout.segments,
                continued_ends(layout.walls),
                self.real[self._vr_length],
                widths,
                values["stiffness"],
                values["damping"],
                values["friction"],
                masses,
                values["contact_mass_fraction"],
            )

    def _inputs(self) -> np.ndarray:
        """The inputs as rows x, y, theta, vx, vy, omega, each over the links."""
        return self.real[self._vr_pose].reshape(-1, len(INPUTS)).T

    def advance(self, t: float, h: float) -> None:
        if self.contact is not None:  # the sides of the walls the links are on, at the step's start
            x, y, theta, *_ = self._inputs()
            self.contact.remember(x, y, theta)
        self.step = h

    def compute_outputs(self) -> None:
        x, y, theta, vx, vy, omega = self._inputs()
        force, torque = self.drag(theta, np.column_stack((vx, vy)), omega)
        n = self.n_links
        if self.contact is None:
            contact_force, count, overlap = np.zeros((n, 2)), np.zeros(n), 0.0
        else:
            c = self.contact.forces(x, y, theta, vx, vy, omega, self.step)
            force, torque = force + c.force, torque + c.torque
            contact_force, count, overlap = c.force, c.count, float(c.depth.max())
        self.publish(self._vr_out, np.column_stack((force, torque)).ravel())
        self.publish(self._vr_contact, np.column_stack((contact_force, count)).ravel())
        self.publish(self._vr_total, np.array([count.sum(), float(np.hypot(*contact_force.T).sum()), overlap]))

    def save_state(self) -> Any:
        sides = None if self.contact is None or self.contact.sides is None else self.contact.sides.copy()
        return {"sides": sides, "step": self.step}

    def restore_state(self, state: Any) -> None:
        self.step = state["step"]
        if self.contact is not None:
            self.contact.sides = None if state["sides"] is None else state["sides"].copy()
