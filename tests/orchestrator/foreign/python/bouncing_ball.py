"""BouncingBall: a ball dropped on the floor, with impacts as events inside ``do_step``.

Between impacts the flight is a parabola, so the step is exact: it finds the time of
each impact inside the step (a root of the parabola), reflects the velocity with the
coefficient of restitution ``e`` and flies on. An impact slower than ``v_min`` (or any
impact when ``mode`` is ``"stick"``) leaves the ball resting on the floor.

Integer, Boolean and String variables: ``bounces`` counts impacts, ``impact`` is true
when the last step held one, ``resting`` once the ball has stopped; ``mode`` is a String
parameter.
"""

import ctypes
import math

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String

# pythonfmu 0.7.0's loader runs this script again at every fmi2Instantiate and then
# releases one reference too many to its namespace, so a second instance in one process
# would find it freed (a crash at a later garbage collection). Every pythonfmu 0.7.0
# FMU that is instantiated more than once per process needs this line.
ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))


class BouncingBall(Fmi2Slave):
    author = "a stand-in for a foreign tool"
    description = "Bouncing ball with exact impacts inside each step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.g = 9.81
        self.e = 0.8
        self.h0 = 1.0
        self.v_min = 0.5
        self.mode = "bounce"
        self.h = 1.0
        self.v = 0.0
        self.bounces = 0
        self.impact = False
        self.resting = False
        parameter = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Real("g", **parameter))
        self.register_variable(Real("e", **parameter))
        self.register_variable(Real("h0", **parameter))
        self.register_variable(Real("v_min", **parameter))
        self.register_variable(String("mode", **parameter))
        self.register_variable(Real("h", causality=Fmi2Causality.output))
        self.register_variable(Real("v", causality=Fmi2Causality.output))
        self.register_variable(Integer("bounces", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("impact", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("resting", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))

    def exit_initialization_mode(self):
        self.h, self.v = self.h0, 0.0
        if self.mode not in ("bounce", "stick"):
            raise ValueError(f"mode must be 'bounce' or 'stick', got {self.mode!r}")

    def do_step(self, current_time, step_size):
        self.impact = False
        left = step_size
        while left > 0 and not self.resting:
            # time to the floor: h + v s - g s^2 / 2 = 0, the positive root
            s = (self.v + math.sqrt(self.v**2 + 2 * self.g * self.h)) / self.g
            if s > left:
                self.h += self.v * left - 0.5 * self.g * left**2
                self.v -= self.g * left
                break
            speed = self.g * s - self.v  # downwards, at the impact
            self.h, left = 0.0, left - s
            self.bounces += 1
            self.impact = True
            self.v = self.e * speed
            if self.mode == "stick" or self.v < self.v_min:
                self.v, self.resting = 0.0, True
        return True
