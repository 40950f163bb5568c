"""Workarounds for two bugs of pythonfmu 0.7.0's prebuilt FMI wrapper, in what we ship.

Both live in the C++ wrapper every pythonfmu FMU carries; we cannot rebuild it, so
every FMU we build works around them from the Python side:

- :data:`LOADER_FIX`, the first lines of each generated FMU script: a second instance
  of one FMU in one process crashed;
- :func:`guard_interpreter_exit`, called by every slave: a non-Python host aborted at
  process exit after freeing the instances.
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

# pythonfmu 0.7's loader runs an FMU's script again at every fmi2Instantiate and then
# releases one reference too many to its namespace (findClass decrefs the borrowed module
# dict), so a second instance in one process finds it freed and crashes. Every script we
# build starts with this line, which takes that reference back each time the script runs.
LOADER_FIX = (
    "import ctypes  # see simuun's fmus/workarounds.py\nctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))\n\n"
)


_EXIT_GUARDED: set[int] = set()  # dlopen handles of wrappers already guarded


def guard_interpreter_exit(resources: str | None) -> bool:
    """Make pythonfmu 0.7.0's Linux wrapper finalize Python once, before its own teardown.

    The wrapper (``binaries/linux64/<model>.so``) keeps the embedded interpreter in a
    global ``std::shared_ptr<PyState>``; releasing it runs ``Py_Finalize`` (when the
    wrapper started Python, i.e. in a non-Python host). That pointer is released twice
    when the library is still loaded at process exit, which is always the case: its
    STB_GNU_UNIQUE symbols make ``dlclose`` a no-op. First its static destructor
    (``__cxa_atexit``, run by ``exit``) finalizes Python and frees the control block;
    then its ``__attribute__((destructor))`` (run later by ``_dl_fini``) calls
    ``finalizePythonInterpreter``, i.e. ``pyState = nullptr`` on the destroyed
    object, which decrements a use count inside the freed block. Where glibc has put
    that chunk in its unsorted bin, this corrupts the list, and the next ``free`` (numpy's
    bundled libgfortran closing its units) aborts with "free(): corrupted unsorted
    chunks". We register the wrapper's own exported ``finalizePythonInterpreter`` with
    ``__cxa_atexit``: registered after the library was loaded, it runs before that
    static destructor, resets the pointer properly (``Py_Finalize`` then runs while
    every library is intact, as in a normal Python exit) and leaves both later
    teardown steps an empty pointer. We also pin the library (``RTLD_NODELETE``) so
    the function stays mapped until exit. In a Python host (fmpy) the wrapper never
    owned the interpreter and the handler only frees the empty ``PyState``.

    ``resources`` is the FMU's resources folder (pythonfmu's ``resources`` argument).
    Returns True when the guard is in place; False when there is nothing to guard
    (not Linux, no FMU around us such as at build time, or no such wrapper loaded).
    """
    if not resources or not sys.platform.startswith("linux"):
        return False
    for library in sorted((Path(resources).parent / "binaries" / "linux64").glob("*.so")):
        try:  # only a library that is loaded already; pin it there
            lib = ctypes.CDLL(str(library), mode=os.RTLD_NOW | os.RTLD_NOLOAD | os.RTLD_NODELETE)
        except OSError:
            continue
        if lib._handle in _EXIT_GUARDED:
            return True
        try:
            finalize = lib["finalizePythonInterpreter"]
        except AttributeError:  # not pythonfmu's wrapper
            continue
        cxa_atexit = ctypes.CDLL(None)["__cxa_atexit"]
        cxa_atexit.argtypes = (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
        cxa_atexit.restype = ctypes.c_int
        if cxa_atexit(ctypes.cast(finalize, ctypes.c_void_p), None, None) == 0:
            _EXIT_GUARDED.add(lib._handle)
            return True
    return False
