"""Logic: direct feedthrough of Real, Integer, Boolean and String inputs, and a discrete state.

Outputs, from the inputs of the same instant (pythonfmu declares no dependencies, so
every output depends on every input):

- ``y = k * x + n`` (Real), ``n_echo = n`` (Integer), ``over = n >= limit`` (Boolean),
  ``quiet = not flag`` (Boolean);
- ``flags``: how many steps started with ``flag`` true (Integer, a state);
- ``tag_length``, ``word_length``: the lengths of the String parameter ``tag`` and of
  the String input ``word``.
"""

import ctypes

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String

# pythonfmu 0.7.0's loader runs this script again at every fmi2Instantiate and then
# releases one reference too many to its namespace, so a second instance in one process
# would find it freed (a crash at a later garbage collection). Every pythonfmu 0.7.0
# FMU that is instantiated more than once per process needs this line.
ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))


class Logic(Fmi2Slave):
    author = "a stand-in for a foreign tool"
    description = "Feedthrough of Real, Integer and Boolean signals"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 2.0
        self.limit = 3
        self.x = 0.0
        self.n = 0
        self.flag = False
        self.flags = 0
        self.tag = "logic"
        self.word = ""
        parameter = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Real("k", **parameter))
        self.register_variable(Integer("limit", **parameter))
        self.register_variable(String("tag", **parameter))
        self.register_variable(Real("x", causality=Fmi2Causality.input))
        self.register_variable(Integer("n", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(String("word", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        discrete = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.discrete)
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=lambda: self.k * self.x + self.n))
        self.register_variable(Integer("n_echo", getter=lambda: self.n, **discrete))
        self.register_variable(Boolean("over", getter=lambda: self.n >= self.limit, **discrete))
        self.register_variable(Boolean("quiet", getter=lambda: not self.flag, **discrete))
        self.register_variable(Integer("flags", **discrete))
        self.register_variable(Integer("tag_length", getter=lambda: len(self.tag), **discrete))
        self.register_variable(Integer("word_length", getter=lambda: len(self.word), **discrete))

    def do_step(self, current_time, step_size):
        if self.flag:
            self.flags += 1
        return True
