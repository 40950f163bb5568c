"""Build our FMI 2.0 Co-Simulation FMUs with pythonfmu.

An FMU of a kind comes from its subsystem's folder ``fmus/<folder>/`` and carries, under
``resources/``, a private copy of exactly what it runs: the common modules of
:mod:`fmus`, the folder's physics modules and data, and of the folder's adapters only
its own, ``<kind>_slave.py`` with the class ``<Kind>Slave``. That copy is a package
named after a hash of its content, and the FMU's script a module named after the FMU
and that hash. FMUs whose code differs (kinds of one folder among them, by their
adapters) therefore never share a module name: they load into one Python process side
by side, none importing another's modules from an extraction folder that may be gone
by then; and no FMU needs simuun installed. pythonfmu writes no output dependencies and
no units, so the builder rewrites ``<ModelStructure>`` from the dependencies each adapter
declares with its outputs, gives each Real the unit declared with it (FMI 2.0
``<UnitDefinitions>`` from :data:`fmus.units.UNITS`), and records that the FMU takes its
start values from its own model description (:mod:`orchestrator.starts`), which lets a
written ``.ssp`` carry a system's values inside its FMU copies. A folder's C kernels
(``*.c``, :mod:`fmus.kernels`) are compiled into the copy with the system's C compiler
(``$CC``, else ``cc`` or ``gcc``); where there is none, the FMU is built without them and
runs the same equations in numpy, more slowly.
"""

from __future__ import annotations

import fcntl
import hashlib
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import zipfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

# imported with this module, before any FMU runs in the process: a pythonfmu FMU puts its
# resources, which hold a copy of pythonfmu without the binaries, on sys.path, and a
# builder first imported after that builds FMUs that cannot load
from pythonfmu import FmuBuilder

import fmus
from fmus.body_chain.parapodia import check_parapodia_links
from fmus.units import UNITS
from fmus.workarounds import LOADER_FIX
from orchestrator import starts
from orchestrator.archive import read_member, verify_archive
from orchestrator.errors import ArchiveError
from orchestrator.files import write_atomically

_log = logging.getLogger(__name__)  # "building X.fmu": the command line shows it as progress
PACKAGE_ROOT = Path(fmus.__file__).resolve().parent
# modules every FMU carries beside its subsystem's folder
_COMMON = ("__init__.py", "slave.py", "integrate.py", "units.py", "workarounds.py", "files.py", "kernels.py")
# the subsystem folder of each kind; the kind's adapter there follows from its name
_FOLDERS = {
    "body_chain": "body_chain",
    "drag_model": "drag_model",
    "environment": "drag_model",
    "friction": "drag_model",
    "gait": "cpg",
    "cpg": "cpg",
    "sensors": "sensors",
    "centering": "cpg",
}
KINDS = tuple(_FOLDERS)
# other folders whose physics (not adapters) a kind's FMU also carries: the body can
# evaluate the environment forces from its own motion (fmus/body_chain/environment.py);
# the environment of drag and wall contact reads wall layouts as the sensors do
_ALSO_CARRIES = {"body_chain": ("drag_model",), "environment": ("sensors",)}
_ADAPTER = "_slave"  # module <kind>_slave holds the kind's adapter, class <Kind>Slave
# kinds whose variables also depend on a sensor array (FmuSpec.sensors)
_SENSOR_KINDS = ("sensors", "centering")
# kinds whose variables also depend on the links carrying parapodia (FmuSpec.parapodia)
_PARAPODIA_KINDS = ("body_chain", "gait")
ACTUATIONS = ("prescribed", "torque")
_DATA = (".json", ".txt")  # package data files copied into the FMUs


def default_fmu_dir() -> Path:
    """Where FMUs are built and reused when no folder is given: this machine's cache,
    ``$XDG_CACHE_HOME/simuun/fmus`` (``~/.cache/simuun/fmus``)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "simuun" / "fmus"


class BuildError(RuntimeError):
    """An FMU could not be built."""


@dataclass(frozen=True)
class FmuSpec:
    """What fixes an FMU's variables: its kind, the number of links, the actuation, for
    the ``sensors`` and ``centering`` kinds the sensor array: the link carrying each
    sensor pair, in order (e.g. ``(1, 1)``: two pairs on the head), and for the
    ``body_chain`` (prescribed motion) and ``gait`` kinds the links carrying parapodia
    (report section 2.1), increasing (e.g. ``(1, 2, 3)``)."""

    kind: str
    n_links: int
    actuation: str = "prescribed"
    sensors: tuple[int, ...] = ()
    parapodia: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in _FOLDERS:
            raise BuildError(f"unknown FMU kind {self.kind!r}; choose from {sorted(_FOLDERS)}")
        if not isinstance(self.n_links, int) or self.n_links < 2:
            raise BuildError(f"an FMU needs at least 2 links, got {self.n_links}")
        if self.actuation not in ACTUATIONS:
            raise BuildError(f"actuation must be one of {ACTUATIONS}, got {self.actuation!r}")
        if self.kind in _SENSOR_KINDS:
            links = tuple(self.sensors)
            if not links or any(not isinstance(k, int) or not 1 <= k <= self.n_links for k in links):
                raise BuildError(
                    f"a {self.kind} FMU needs one or more sensor pairs, each on a link 1..{self.n_links}, "
                    f"got {self.sensors!r}"
                )
            if list(links) != sorted(links):
                raise BuildError(f"list the sensor pairs link by link (non-decreasing), got {links}")
            object.__setattr__(self, "sensors", links)
        elif self.sensors:
            raise BuildError(f"a {self.kind} FMU has no sensors")
        if self.parapodia:
            if self.kind not in _PARAPODIA_KINDS:
                raise BuildError(f"a {self.kind} FMU has no parapodia (only {' and '.join(_PARAPODIA_KINDS)} do)")
            if self.actuation != "prescribed":
                raise BuildError(
                    "parapodia move by prescribed joint motion only: build the body chain with "
                    "actuation prescribed, not torque"
                )
            try:
                object.__setattr__(self, "parapodia", check_parapodia_links(tuple(self.parapodia), self.n_links))
            except ValueError as exc:
                raise BuildError(str(exc)) from None

    @property
    def model_identifier(self) -> str:
        if self.kind == "sensors":  # e.g. Sensors7L1x2: 7 links, two pairs on link 1
            groups = sorted(set(self.sensors))
            return f"Sensors{self.n_links}" + "".join(f"L{k}x{self.sensors.count(k)}" for k in groups)
        if self.kind == "centering":  # only the number of pairs fixes its variables
            return f"Centering{len(self.sensors)}"
        name = _camel(self.kind) + str(self.n_links)
        if self.kind == "body_chain":
            name += self.actuation.capitalize()
        if self.parapodia:  # e.g. BodyChain7PrescribedP1_2_3: a pair on links 1, 2 and 3
            name += "P" + "_".join(map(str, self.parapodia))
        return name


def _camel(kind: str) -> str:
    """``body_chain`` -> ``BodyChain``: how a kind is spelled in class names."""
    return "".join(part.capitalize() for part in kind.split("_"))


def _adapter(kind: str) -> tuple[str, str]:
    """The module (in the kind's folder) and the class of the kind's adapter."""
    return kind + _ADAPTER, _camel(kind) + "Slave"


def _sources(kind: str) -> list[Path]:
    """What an FMU of this kind carries: the common modules, its folder's physics
    modules and data (and those of :data:`_ALSO_CARRIES`), and its own adapter (not the
    other kinds' of that folder)."""
    physics: list[Path] = []
    data: list[Path] = []
    for name in (_FOLDERS[kind], *_ALSO_CARRIES.get(kind, ())):
        folder = PACKAGE_ROOT / name
        physics += [path for path in sorted(folder.glob("*.py")) if not path.stem.endswith(_ADAPTER)]
        physics += sorted(folder.glob("*.c"))  # compiled kernels, built into the copy (_build)
        # data the physics reads from its own package (the sensors' bundled wall layouts)
        data += sorted(path for path in folder.glob("*/*") if path.suffix in _DATA)
    adapter = PACKAGE_ROOT / _FOLDERS[kind] / f"{_adapter(kind)[0]}.py"
    return [PACKAGE_ROOT / name for name in _COMMON] + physics + [adapter] + data


def _kernels(kind: str) -> list[Path]:
    """The C kernels an FMU of this kind carries (:data:`_sources`)."""
    return [path for path in _sources(kind) if path.suffix == ".c"]


def source_hash(kind: str) -> str:
    """A digest of exactly what an FMU of this kind carries, file names and content."""
    digest = hashlib.sha256()
    for path in _sources(kind):
        digest.update(path.relative_to(PACKAGE_ROOT).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:10]


def _script(spec: FmuSpec, package: str) -> str:
    module, adapter = _adapter(spec.kind)
    return (
        f'"""{spec.model_identifier}: generated by simuun; loads the physics bundled beside it."""\n'
        + LOADER_FIX
        + f"from {package}.{_FOLDERS[spec.kind]}.{module} import {adapter}\n\n\n"
        f"class {spec.model_identifier}({adapter}):\n"
        f"    n_links = {spec.n_links}\n"
        f"    actuation = {spec.actuation!r}\n"
        + (f"    sensor_links = {spec.sensors!r}\n" if spec.sensors else "")
        + (f"    parapodia = {spec.parapodia!r}\n" if spec.parapodia else "")
    )


def _units(root: ET.Element, units: dict[str, str]) -> None:
    """Give each Real its unit and define the units used in ``<UnitDefinitions>``."""
    variables = root.find("ModelVariables")
    assert variables is not None  # pythonfmu writes them
    for variable in variables:
        unit = units.get(variable.get("name", ""))
        real = variable.find("Real")
        if unit is not None and real is not None:
            real.set("unit", unit)
    used = sorted(set(units.values()), key=list(UNITS).index)
    if used:  # FMI 2.0 wants it right after the ModelExchange/CoSimulation elements
        definitions = ET.Element("UnitDefinitions")
        for name in used:
            ET.SubElement(
                ET.SubElement(definitions, "Unit", name=name),
                "BaseUnit",
                {base: str(exponent) for base, exponent in UNITS[name].items()},
            )
        co_simulation = root.find("CoSimulation")
        assert co_simulation is not None
        root.insert(list(root).index(co_simulation) + 1, definitions)


def _reads_own_start_values(root: ET.Element) -> None:
    """Declare (``<VendorAnnotations>``, just before the variables) that the FMU takes its
    start values from this file, as :class:`fmus.slave.ArraySlave` does."""
    vendor = ET.Element("VendorAnnotations")
    ET.SubElement(ET.SubElement(vendor, "Tool", name=starts.TOOL), starts.ELEMENT, source=starts.SOURCE)
    variables = root.find("ModelVariables")
    assert variables is not None
    root.insert(list(root).index(variables), vendor)


def _model_structure(root: ET.Element, dependencies: dict[str, list[str]]) -> None:
    """Replace ``<ModelStructure>`` with the outputs and their true dependencies."""
    variables, structure = root.find("ModelVariables"), root.find("ModelStructure")
    assert variables is not None and structure is not None  # pythonfmu writes them
    index = {v.get("name"): i for i, v in enumerate(variables, start=1)}
    outputs = [v.get("name", "") for v in variables if v.get("causality") == "output"]
    for child in list(structure):
        structure.remove(child)
    if not outputs:
        return
    node = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for name in outputs:
        deps = " ".join(str(i) for i in sorted(index[d] for d in dependencies.get(name, [])))
        ET.SubElement(node, "Unknown", index=str(index[name]), dependencies=deps)
        ET.SubElement(initial, "Unknown", index=str(index[name]))


@contextmanager
def _building(what: str, *modules: str) -> Iterator[None]:
    """Run pythonfmu's builder on the script of an FMU, then forget what it imported.

    The builder imports the script, from a folder it adds to ``sys.path``, with
    ``modules`` (the script's and its private package's, named by their top level);
    forgetting them makes loading the FMU later import the copy inside its own
    resources. The builder raises bare exceptions of many kinds: they become
    :class:`BuildError` naming ``what`` was built.
    """
    saved_path, saved_modules = list(sys.path), set(sys.modules)
    try:
        yield
    except Exception as exc:
        raise BuildError(f"building {what} failed: {exc}") from exc
    finally:
        sys.path[:] = saved_path
        for name in set(sys.modules) - saved_modules:
            if name.split(".")[0] in modules:
                del sys.modules[name]


def build_fmu(spec: FmuSpec, dest: str | Path) -> Path:
    """Build one FMU into the folder ``dest`` and return its path.

    An FMU already there, built from the same sources, is reused. Processes building
    the same FMU into one folder at once (a sweep's workers on one machine) take turns,
    so it is built and written once. Raises :class:`BuildError` when pythonfmu fails and
    :class:`orchestrator.files.OutputError` when the FMU cannot be written.
    """
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    # an FMU built without its kernels runs other code: in one process it must not share
    # the modules (and so the kernels) of one built with them
    digest = source_hash(spec.kind) + ("" if c_compiler() or not _kernels(spec.kind) else "py")
    package = f"simuun_fmus_{digest}"
    module = f"simuun_{spec.model_identifier.lower()}_{digest}"
    target = dest / f"{spec.model_identifier}.fmu"
    if _reusable(target, module):
        return target
    with _one_builder(target):
        if not _reusable(target, module):  # another process may have built it meanwhile
            _build(spec, package, module, target)
    return target


@contextmanager
def _one_builder(target: Path) -> Iterator[None]:
    """Hold the lock file beside ``target`` (released when this process ends, however)."""
    try:
        lock = open(target.with_name(f".{target.name}.lock"), "a")
    except OSError as exc:
        raise BuildError(f"cannot lock {target} for building ({exc.strerror or exc})") from exc
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def _build(spec: FmuSpec, package: str, module: str, target: Path) -> None:
    _log.info("building %s", target.name)
    with tempfile.TemporaryDirectory(prefix="simuun_build_") as workdir:
        tmp = Path(workdir)
        for path in _sources(spec.kind):
            copy = tmp / package / path.relative_to(PACKAGE_ROOT)
            copy.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, copy)
            if copy.suffix == ".c":
                compile_kernel(copy, copy.with_suffix(".so"))
        script = tmp / f"{module}.py"
        script.write_text(_script(spec, package))
        with _building(spec.model_identifier, module, package):
            built = FmuBuilder.build_FMU(
                script, dest=tmp / "out", project_files=[tmp / package], canGetAndSetFMUstate=True
            )
            model = getattr(sys.modules[module], spec.model_identifier)(instance_name="interface")
            dependencies, units = model.output_dependencies(), model.units()
        _rewrite(
            built,
            target,
            lambda root: _model_structure(root, dependencies),
            lambda root: _units(root, units),
            _reads_own_start_values,
        )


def c_compiler() -> str | None:
    """The C compiler kernels are built with: ``$CC``, else ``cc`` or ``gcc`` on the PATH."""
    found = (shutil.which(name) for name in (os.environ.get("CC"), "cc", "gcc") if name)
    return next((path for path in found if path), None)


_said_no_compiler = False  # said once per process, not once per kernel


def compile_kernel(source: Path, library: Path) -> bool:
    """Compile the C kernel ``source`` into the shared library ``library``; False (and a
    warning, the first time) when there is no C compiler. Raises :class:`BuildError` when
    it does not compile."""
    global _said_no_compiler
    compiler = c_compiler()
    if compiler is None:
        if not _said_no_compiler:
            _log.warning(
                "no C compiler (set CC, or put cc or gcc on the PATH): the FMUs are built without their "
                "compiled kernels (%s, ...) and run their numpy form, several times slower",
                source.name,
            )
            _said_no_compiler = True
        return False
    proc = subprocess.run(
        [compiler, "-O2", "-shared", "-fPIC", "-o", str(library), str(source), "-lm"], capture_output=True, text=True
    )
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise BuildError(f"compiling the kernel {source.name} with {compiler} failed: {last}")
    return True


def build_script_fmu(source: str, folder: str | Path, **options: Any) -> Path:
    """Build a pythonfmu FMU from the script text ``source`` into ``folder``; return its path.

    For small FMUs that stand in for another tool's (tests, benchmarks): ``source``
    defines one :class:`pythonfmu.Fmi2Slave` subclass, whose name becomes the model
    identifier, and ``options`` go to ``pythonfmu.FmuBuilder.build_FMU`` (e.g.
    ``canGetAndSetFMUstate=True``). The script gets :data:`fmus.workarounds.LOADER_FIX`
    first, so that the FMU can be instantiated more than once in a process, and is a
    module named after a hash of its text, so that two different scripts never share a
    module name there. pythonfmu declares no output dependencies: see
    :func:`set_output_dependencies`.
    """
    text = LOADER_FIX + textwrap.dedent(source)
    module = f"simuun_script_{hashlib.sha256(text.encode()).hexdigest()[:10]}"
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="simuun_build_") as tmp:
        script = Path(tmp) / f"{module}.py"
        script.write_text(text)
        with _building(f"the FMU of script {module}", module):
            return FmuBuilder.build_FMU(script, dest=folder, **options)


def _reusable(fmu: Path, module: str) -> bool:
    """Whether the FMU at ``fmu`` was built from the sources that give ``module`` and is
    undamaged: a cached FMU with a bad member is rebuilt, not reused on every run."""
    if not fmu.is_file():
        return False
    try:
        verify_archive(fmu)
        return read_member(fmu, "resources/slavemodule.txt").decode(errors="replace").strip() == module
    except ArchiveError:
        return False


def set_output_dependencies(fmu: str | Path, dependencies: dict[str, list[str]]) -> Path:
    """Rewrite an FMU's ``<ModelStructure>`` in place with these output dependencies."""
    fmu = Path(fmu)
    _rewrite(fmu, fmu, lambda root: _model_structure(root, dependencies))
    return fmu


def _rewrite(built: Path, target: Path, *edits: Callable[[ET.Element], None]) -> None:
    """Write the FMU ``built`` to ``target`` (atomically: builds may run side by side)
    with its model description changed by each of ``edits`` and without compiled bytecode."""
    with zipfile.ZipFile(built) as src:
        root = ET.fromstring(src.read("modelDescription.xml"))
        for edit in edits:
            edit(root)
        ET.indent(root)

        def write(path: Path) -> None:
            with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as out:
                for item in src.infolist():
                    if item.filename == "modelDescription.xml":
                        out.writestr(item.filename, ET.tostring(root, encoding="UTF-8", xml_declaration=True))
                    elif not item.filename.endswith(".pyc"):
                        out.writestr(item, src.read(item.filename))

        write_atomically(target, write)


def build_fmus(
    n_links: int,
    dest: str | Path,
    kinds: Sequence[str] = KINDS,
    actuations: Sequence[str] = ACTUATIONS,
    sensors: tuple[int, ...] = (1, 1),
    parapodia: tuple[int, ...] = (),
) -> dict[FmuSpec, Path]:
    """Build every FMU of ``kinds`` for ``n_links`` into the folder ``dest``: the body
    chain once per actuation of ``actuations``, the sensors and the centering controller
    for the sensor pairs on the links ``sensors`` (the report's: two pairs on the head),
    the body chain and the gait with a pair of parapodia on each of the links ``parapodia``.

    Raises :class:`BuildError` naming an unknown kind or actuation, a bad sensor array,
    parapodia on a torque-driven body or a failed build.
    """
    unknown = [kind for kind in kinds if kind not in _FOLDERS]
    if unknown:
        raise BuildError(f"unknown FMU kind {unknown[0]!r}; choose from {', '.join(KINDS)}")
    specs = []
    for kind in dict.fromkeys(kinds):
        if kind == "body_chain":
            specs += [
                FmuSpec(kind, n_links, actuation, parapodia=tuple(parapodia)) for actuation in dict.fromkeys(actuations)
            ]
        else:
            specs.append(
                FmuSpec(
                    kind,
                    n_links,
                    sensors=tuple(sensors) if kind in _SENSOR_KINDS else (),
                    parapodia=tuple(parapodia) if kind in _PARAPODIA_KINDS else (),
                )
            )
    return {spec: build_fmu(spec, dest) for spec in specs}


def build_swimmer_fmus(n_links: int, dest: str | Path, actuation: str = "prescribed") -> dict[str, Path]:
    """The body chain, drag model and (for prescribed motion) gait FMUs for ``n_links``."""
    kinds = ["body_chain", "drag_model"] + (["gait"] if actuation == "prescribed" else [])
    return {kind: build_fmu(FmuSpec(kind, n_links, actuation), dest) for kind in kinds}
