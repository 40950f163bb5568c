"""The engine stands alone: nothing under ``orchestrator/`` imports ``fmus`` or ``simuun``.

Imports point one way (simuun -> orchestrator, fmus; orchestrator -> fmpy only), so that
the engine co-simulates any tool's FMUs without the application. The imports are read
with :mod:`ast`, not by grepping, so that none is missed: imports inside functions,
relative imports (resolved against the module's package), and ``importlib.import_module``
or ``__import__`` of a literal name.
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

ENGINE = "orchestrator"
FORBIDDEN = ("fmus", "simuun")
PACKAGE_DIR = Path(__file__).resolve().parents[2] / ENGINE


def _outside(name: str) -> str | None:
    """Why the absolute module ``name`` may not be imported by the engine, or None."""
    top = name.partition(".")[0]
    return f"imports the application package '{top}'" if top in FORBIDDEN else None


def _resolve(level: int, name: str | None, package: str) -> str | None:
    """The absolute module a relative import names, or None when it leaves the engine.

    Python resolves ``from ..x import y`` in package ``a.b`` to ``a.x``; a level that
    climbs above ``orchestrator`` leaves the engine whatever it then names.
    """
    parts = package.split(".")  # starts with "orchestrator": the checked modules are the engine's
    kept = len(parts) - level + 1  # "." is the package itself, each further dot its parent
    if kept < 1:
        return None
    return ".".join(parts[:kept] + ([name] if name else []))


def _dynamic_name(call: ast.Call) -> str | None:
    """The literal module name of ``importlib.import_module("x")``, ``import_module("x")``
    or ``__import__("x")``; None for any other call."""
    func = call.func
    called = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else None
    if called not in ("import_module", "__import__") or not call.args:
        return None
    first = call.args[0]
    return first.value if isinstance(first, ast.Constant) and isinstance(first.value, str) else None


def forbidden_imports(source: str, module: str, filename: str, is_package: bool = False) -> list[str]:
    """``"file:line: import statement (reason)"`` for every import of ``fmus`` or
    ``simuun`` in ``source``, the text of the engine module ``module``, anywhere in it."""
    package = module if is_package else module.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source, filename)):
        reasons: list[str | None] = []
        if isinstance(node, ast.Import):
            reasons = [_outside(alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            reasons = [_outside(node.module or "")]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(node.level, node.module, package)
            reasons = ["climbs out of the engine package" if target is None else _outside(target)]
        elif isinstance(node, ast.Call) and (name := _dynamic_name(node)) is not None:
            if name.startswith("."):
                level = len(name) - len(name.lstrip("."))
                target = _resolve(level, name.lstrip(".") or None, package)
                reasons = ["climbs out of the engine package" if target is None else _outside(target)]
            else:
                reasons = [_outside(name)]
        for reason in filter(None, reasons):
            found.append((node.lineno, f"{filename}:{node.lineno}: {ast.unparse(node)} ({reason})"))
    return [problem for _, problem in sorted(found)]  # ast.walk goes breadth first


def engine_modules() -> list[tuple[Path, str, bool]]:
    """(file, module name, is a package) for every module of the engine."""
    modules = []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
        is_package = parts[-1] == "__init__"
        modules.append((path, ".".join(parts[:-1] if is_package else parts), is_package))
    return modules


def test_the_engine_imports_neither_fmus_nor_simuun():
    modules = engine_modules()
    names = {name for _, name, _ in modules}
    assert {"orchestrator", "orchestrator.master", "orchestrator.ssp", "orchestrator.ssp.read"} <= names
    root = PACKAGE_DIR.parent
    problems = [
        problem
        for path, name, is_package in modules
        for problem in forbidden_imports(
            path.read_text(encoding="utf-8"), name, str(path.relative_to(root)), is_package
        )
    ]
    assert not problems, "the engine must not import the application:\n" + "\n".join(problems)


def test_the_checker_finds_every_kind_of_violation():
    source = textwrap.dedent("""\
        import numpy
        import fmus.body_chain
        from simuun import swimmers
        from . import system
        from ..ssp import read
        from ... import elsewhere


        def later():
            import importlib
            import os, simuun.cli as cli
            importlib.import_module("fmus.drag_model")
            importlib.import_module("...beyond")
            __import__("simuun")
            importlib.import_module(os.environ["X"])  # not a literal: cannot be judged
        """)
    problems = forbidden_imports(source, "orchestrator.ssp.write", "fake.py")
    assert [problem.split(" (")[0] for problem in problems] == [
        "fake.py:2: import fmus.body_chain",
        "fake.py:3: from simuun import swimmers",
        "fake.py:6: from ... import elsewhere",
        "fake.py:11: import os, simuun.cli as cli",
        "fake.py:12: importlib.import_module('fmus.drag_model')",
        "fake.py:13: importlib.import_module('...beyond')",
        "fake.py:14: __import__('simuun')",
    ]
    assert problems[2].endswith("(climbs out of the engine package)")
    assert problems[0].endswith("(imports the application package 'fmus')")


def test_relative_imports_resolve_against_the_package():
    # in orchestrator/master.py ".." is already above the engine; in orchestrator/ssp/ it is not
    assert forbidden_imports("from .. import fmus", "orchestrator.master", "m.py") == [
        "m.py:1: from .. import fmus (climbs out of the engine package)"
    ]
    assert forbidden_imports("from .. import errors", "orchestrator.ssp.read", "r.py") == []
    assert forbidden_imports("from .. import errors", "orchestrator.ssp", "i.py", is_package=True) == []
    assert forbidden_imports("from ... import x", "orchestrator.ssp", "i.py", is_package=True) != []
