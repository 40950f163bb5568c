"""SSP 1.0 files: round trips, files from other tools, and hostile archives and XML."""

from __future__ import annotations

import math
import os
import shutil
import struct
import zipfile
from pathlib import Path

import pytest
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from orchestrator.errors import SSPError
from orchestrator.ssp import NS, SSD_NAME, read_system, write_ssd, write_ssp
from orchestrator.system import Connection, System
from simuun.build import build_swimmer_fmus

N_LINKS = 7
SETTINGS = {
    "stop_time": 15.0,
    "step": 1e-3,
    "algorithm": "gauss-seidel",
    "output_interval": 0.01,
    "extrapolate": True,
    "max_iterations": 5,
}
SETTINGS_AS_TEXT = {
    "stop_time": "15.0",
    "step": "0.001",
    "algorithm": "gauss-seidel",
    "output_interval": "0.01",
    "extrapolate": "true",
    "max_iterations": "5",
}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    return build_swimmer_fmus(N_LINKS, tmp_path_factory.mktemp("fmus"))


def swimmer(fmus: dict[str, Path]) -> System:
    """The 7-link swimmer wired like a Simulink bus, with values of every type we use."""
    system = System("swimmer")
    system.add_component("body", fmus["body_chain"])
    system.add_component("drag", fmus["drag_model"])
    system.add_component("gait", fmus["gait"])
    for q in ("theta", "vx", "vy", "omega"):
        system.connect(f"body.link[*].{q}", f"drag.link[*].{q}")
    for q in ("fx", "fy", "torque"):
        system.connect(f"drag.link[*].{q}", f"body.link[*].{q}")
    for out, ref in (("angle", "angle_ref"), ("rate", "rate_ref"), ("acceleration", "acceleration_ref")):
        system.connect(f"gait.joint[*].{out}", f"body.joint[*].{ref}")
    system.set("body.link[*].mass", 1 / 3)  # needs every digit to survive
    system.set("body.link[1].shape", "rectangle")  # String
    system.set("body.heading0", 0.1 + 0.2)
    system.set("drag.distributed", True)  # Boolean
    system.set("drag.lambda_n", 10.0)
    system.set("gait.frequency", 1.5)
    system.set("gait.phase_lag", 2 * math.pi / N_LINKS)
    return system


@pytest.fixture
def system(fmus) -> System:
    return swimmer(fmus)


def summary(system: System) -> dict:
    """What must survive a round trip: models, wiring, and values with their types."""
    return {
        "name": system.name,
        "models": {n: c.model.model_identifier for n, c in system.components.items()},
        "connections": set(system.connections),
        "values": {n: {k: (type(v), v) for k, v in c.values.items()} for n, c in system.components.items()},
    }


# -- round trips ---------------------------------------------------------------------


def test_ssp_round_trip_keeps_components_connections_values_and_settings(system, tmp_path):
    path = write_ssp(system, tmp_path / "swimmer.ssp", SETTINGS)
    assert path == tmp_path / "swimmer.ssp"
    with zipfile.ZipFile(path) as zf:
        assert set(zf.namelist()) == {SSD_NAME, "resources/body.fmu", "resources/drag.fmu", "resources/gait.fmu"}

    workdir = tmp_path / "work"
    read, settings = read_system(path, workdir)

    assert summary(read) == summary(system)
    assert len(read.connections) == 4 * N_LINKS + 3 * N_LINKS + 3 * (N_LINKS - 1)
    assert read.components["body"].values["link[1].shape"] == "rectangle"
    assert read.components["drag"].values["distributed"] is True
    assert read.components["body"].values["link[4].mass"] == 1 / 3
    assert settings == SETTINGS_AS_TEXT
    assert all(c.fmu.is_relative_to(workdir.resolve()) for c in read.components.values())


def test_ssp_holds_a_default_experiment_and_our_annotation(system, tmp_path):
    path = write_ssp(system, tmp_path / "swimmer.ssp", {"stop_time": 2.5, "step": 0.01})
    with zipfile.ZipFile(path) as zf:
        root = etree.fromstring(zf.read(SSD_NAME))
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (experiment.get("startTime"), experiment.get("stopTime")) == ("0.0", "2.5")
    master = root.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.simuun.master']/simuun:Master", NS)
    assert dict(master.attrib) == {"stop_time": "2.5", "step": "0.01"}
    body = root.find("ssd:System/ssd:Elements/ssd:Component[@name='body']", NS)
    assert body.get("type") == "application/x-fmu-sharedlibrary"
    assert body.get("source") == "resources/body.fmu"
    kinds = {c.get("name"): c.get("kind") for c in body.iterfind("ssd:Connectors/ssd:Connector", NS)}
    assert kinds["link[1].vx"] == "output" and kinds["link[1].fx"] == "input"
    assert kinds["link[1].shape"] == "parameter"
    shape = body.find(".//ssv:Parameter[@name='link[1].shape']/ssv:String", NS)
    assert shape.get("value") == "rectangle"


def test_fmpy_reads_and_validates_our_ssp(system, tmp_path):
    path = write_ssp(system, tmp_path / "swimmer.ssp", SETTINGS)
    ssd = read_ssd(str(path))  # validates against the SSP 1.0 schema
    assert ssd.name == "swimmer"
    assert [e.name for e in ssd.system.elements] == ["body", "drag", "gait"]
    seen = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert seen == {(c.source, c.source_var, c.target, c.target_var) for c in system.connections}
    drag = ssd.system.elements[1]
    parameters = {p.name: (p.type, p.value) for p in drag.parameterBindings[0].parameterValues[0].parameters}
    assert parameters == {"distributed": ("Boolean", "true"), "lambda_n": ("Real", "10.0")}


def test_loose_ssd_round_trip_refers_to_the_fmus_where_they_are(system, fmus, tmp_path):
    path = write_ssd(system, tmp_path / "systems" / "swimmer.ssd", SETTINGS)
    root = etree.fromstring(path.read_bytes())
    sources = {c.get("name"): c.get("source") for c in root.iterfind(".//ssd:Component", NS)}
    relative = Path(os.path.relpath(fmus["body_chain"].resolve(), path.parent.resolve())).as_posix()
    assert sources["body"] == relative and relative.startswith("../")

    read, settings = read_system(path, tmp_path / "unused")

    assert summary(read) == summary(system)
    assert read.components["body"].fmu == fmus["body_chain"].resolve()
    assert settings == SETTINGS_AS_TEXT
    assert not (tmp_path / "unused").exists()  # a loose SSD unpacks nothing


def test_two_components_may_share_one_fmu(fmus, tmp_path):
    system = System("two_gaits")
    system.add_component("left", fmus["gait"])
    system.add_component("right", fmus["gait"])
    system.set("left.frequency", 1.0)
    system.set("right.frequency", 2.0)
    read, settings = read_system(write_ssp(system, tmp_path / "gaits.ssp"), tmp_path / "work")
    assert summary(read) == summary(system)
    assert settings == {}


def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(system, fmus, tmp_path):
    path = write_ssp(system, tmp_path / "swimmer.ssp")
    old = path.read_bytes()
    doomed = tmp_path / "doomed.fmu"
    shutil.copy(fmus["gait"], doomed)
    system.add_component("extra", doomed)
    doomed.unlink()
    with pytest.raises(SSPError, match=r"swimmer\.ssp: cannot be written \(.*doomed\.fmu\)$") as caught:
        write_ssp(system, path)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)
    assert path.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["swimmer.ssp"]


# -- files written by other tools ----------------------------------------------------


def other_tool_ssd(body_source: str, drag_source: str) -> str:
    """An SSD as another tool might write it: default component type, a connection
    written input-first, a system-level binding with a prefix and a .ssv file."""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="Other"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="Other">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="params/drag.ssv" prefix="drag."/>
      <ssd:ParameterBinding>
        <ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="system">
            <ssv:Parameters>
              <ssv:Parameter name="body.link[1].mass"><ssv:Real value="0.25"/></ssv:Parameter>
              <ssv:Parameter name="body.link[2].shape"><ssv:String value="rectangle"/></ssv:Parameter>
            </ssv:Parameters>
          </ssv:ParameterSet>
        </ssd:ParameterValues>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="body" source="{body_source}">
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="body">
                <ssv:Parameters>
                  <ssv:Parameter name="link[1].mass"><ssv:Real value="0.5"/></ssv:Parameter>
                  <ssv:Parameter name="x0"><ssv:Real value="-1.5"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="drag" source="{drag_source}"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="body" startConnector="link[1].fx" endElement="drag" endConnector="link[1].fx"/>
      <ssd:Connection startElement="body" startConnector="link[1].vx" endElement="drag" endConnector="link[1].vx"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="4.5"/>
</ssd:SystemStructureDescription>
"""


DRAG_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet version="1.0" name="drag"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters>
    <ssv:Parameter name="lambda_n"><ssv:Real value="20"/></ssv:Parameter>
    <ssv:Parameter name="distributed"><ssv:Boolean value="1"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def check_other_tool_system(system: System, settings: dict[str, str]) -> None:
    assert set(system.connections) == {
        Connection("drag", "link[1].fx", "body", "link[1].fx"),
        Connection("body", "link[1].vx", "drag", "link[1].vx"),
    }
    # the system-level binding wins over the component's, as SSP prescribes
    assert system.components["body"].values == {"link[1].mass": 0.25, "x0": -1.5, "link[2].shape": "rectangle"}
    assert system.components["drag"].values == {"lambda_n": 20.0, "distributed": True}
    assert settings == {"start_time": "0", "stop_time": "4.5"}


def test_loose_ssd_from_another_tool(fmus, tmp_path):
    folder = tmp_path / "other"
    (folder / "fmus").mkdir(parents=True)
    (folder / "params").mkdir()
    shutil.copy(fmus["drag_model"], folder / "fmus" / "Drag Model.fmu")  # a space, URI-encoded below
    (folder / "params" / "drag.ssv").write_text(DRAG_SSV)
    path = folder / "other.ssd"
    path.write_text(other_tool_ssd(fmus["body_chain"].resolve().as_uri(), "fmus/Drag%20Model.fmu"))

    system, settings = read_system(path, tmp_path / "unused")

    check_other_tool_system(system, settings)
    assert system.components["body"].fmu == fmus["body_chain"].resolve()


def test_ssp_from_another_tool_with_a_parameter_file_inside(fmus, tmp_path):
    path = tmp_path / "other.ssp"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr(SSD_NAME, other_tool_ssd("resources/BodyChain.fmu", "resources/Drag.fmu"))
        zf.writestr("params/drag.ssv", DRAG_SSV)
        zf.write(fmus["body_chain"], "resources/BodyChain.fmu")
        zf.write(fmus["drag_model"], "resources/Drag.fmu")
    system, settings = read_system(path, tmp_path / "work")
    check_other_tool_system(system, settings)


def test_a_parameter_that_matches_no_variable_is_an_error(fmus, tmp_path):
    folder = tmp_path / "other"
    (folder / "params").mkdir(parents=True)
    (folder / "params" / "drag.ssv").write_text(DRAG_SSV.replace('name="lambda_n"', 'name="lambda_nn"'))
    path = folder / "other.ssd"
    path.write_text(other_tool_ssd(fmus["body_chain"].resolve().as_uri(), fmus["drag_model"].resolve().as_uri()))
    with pytest.raises(
        SSPError,
        match=r"^other\.ssd: component 'drag' .*no variable 'lambda_nn'; "
        r"did you mean 'lambda_n'\?$",
    ):
        read_system(path, tmp_path / "unused")


# -- faults and hostile input --------------------------------------------------------


def refused(source: Path, tmp_path: Path, **limits) -> str:
    """Read ``source`` into a fresh workdir; the SSPError's message.

    Checks the message is one line and that nothing was written outside the workdir.
    """
    workdir = tmp_path / "jail" / "work"
    workdir.mkdir(parents=True)
    before = set(tmp_path.rglob("*"))
    with pytest.raises(SSPError) as caught:
        read_system(source, workdir, **limits)
    escaped = [p for p in set(tmp_path.rglob("*")) - before if not p.is_relative_to(workdir)]
    assert escaped == []
    message = str(caught.value)
    assert "\n" not in message
    return message


def make_archive(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def replace_in_ssp(source: Path, target: Path, old: str, new: str, drop: str | None = None) -> Path:
    """Copy an archive, editing its SSD and leaving out the member ``drop``."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as out:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == SSD_NAME:
                text = data.decode()
                assert old in text
                data = text.replace(old, new).encode()
            if item.filename != drop:
                out.writestr(item, data)
    return target


def test_member_with_dotdot_is_refused(tmp_path):
    bad = make_archive(tmp_path / "bad.ssp", {SSD_NAME: b"<x/>", "../evil.txt": b"gotcha"})
    assert refused(bad, tmp_path) == "bad.ssp: member '../evil.txt' escapes the extraction folder"
    assert not (tmp_path / "jail" / "evil.txt").exists()


def test_member_hidden_behind_a_folder_and_dotdot_is_refused(tmp_path):
    bad = make_archive(tmp_path / "bad.ssp", {SSD_NAME: b"<x/>", "resources/../../../evil.txt": b"x"})
    assert "escapes the extraction folder" in refused(bad, tmp_path)


def test_member_with_absolute_path_is_refused(tmp_path):
    target = tmp_path / "absolute_evil.txt"
    bad = make_archive(tmp_path / "bad.ssp", {SSD_NAME: b"<x/>", str(target): b"gotcha"})
    with zipfile.ZipFile(bad) as zf:
        assert str(target) in zf.namelist()  # zipfile kept the absolute name
    assert refused(bad, tmp_path) == f"bad.ssp: member '{target}' has an absolute path"
    assert not target.exists()


def test_symbolic_link_member_is_refused(tmp_path):
    bad = tmp_path / "link.ssp"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr(SSD_NAME, b"<x/>")
        link = zipfile.ZipInfo("resources/body.fmu")
        link.external_attr = 0o120777 << 16  # S_IFLNK
        zf.writestr(link, "/etc/passwd")
    assert refused(bad, tmp_path) == "link.ssp: member 'resources/body.fmu' is a symbolic link"


def test_too_many_members_are_refused(tmp_path):
    bad = make_archive(tmp_path / "many.ssp", {f"m{i}.txt": b"" for i in range(6)})
    assert refused(bad, tmp_path, max_members=5) == "many.ssp: 6 members is more than the limit of 5"


@pytest.fixture(scope="module")
def zip_bomb(tmp_path_factory) -> Path:
    """200 MB of zeros in one member (~200 kB on disk), written in chunks."""
    path = tmp_path_factory.mktemp("bomb") / "bomb.ssp"
    chunk = bytes(2**20)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(SSD_NAME, b"<x/>")
        with zf.open("resources/zeros.bin", "w") as member:
            for _ in range(200):
                member.write(chunk)
    assert path.stat().st_size < 2**20
    return path


def test_zip_bomb_is_refused_by_its_compression_ratio(zip_bomb, tmp_path):
    message = refused(zip_bomb, tmp_path)
    assert message == "bomb.ssp: member 'resources/zeros.bin' inflates more than 100-fold (a zip bomb?)"
    assert not (tmp_path / "jail" / "work" / "resources" / "zeros.bin").exists()


def test_zip_bomb_is_refused_by_the_size_limit(zip_bomb, tmp_path):
    message = refused(zip_bomb, tmp_path, max_unpacked_bytes=10 * 2**20, max_ratio=1e6)
    assert message == "bomb.ssp: unpacks to more than the limit of 10485760 bytes"


def test_member_whose_header_understates_its_size_is_refused(zip_bomb, tmp_path):
    # claim 1000 bytes in both the local and the central header: nothing big may land on disk
    data = bytearray(zip_bomb.read_bytes())
    name = b"resources/zeros.bin"
    local, central = data.index(name) - 30, data.rindex(name) - 46
    assert data[local : local + 4] == b"PK\x03\x04" and data[central : central + 4] == b"PK\x01\x02"
    struct.pack_into("<I", data, local + 22, 1000)
    struct.pack_into("<I", data, central + 24, 1000)
    liar = tmp_path / "liar.ssp"
    liar.write_bytes(bytes(data))
    with zipfile.ZipFile(liar) as zf:
        assert zf.getinfo("resources/zeros.bin").file_size == 1000
    message = refused(liar, tmp_path)
    assert message.startswith("liar.ssp: member 'resources/zeros.bin' is corrupt")
    assert not (tmp_path / "jail" / "work" / "resources" / "zeros.bin").exists()


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol1 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol2 "&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
 <!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
 <!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
 <!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
 <!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">
]>
<ssd:SystemStructureDescription version="1.0" name="&lol9;"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription">
  <ssd:System name="&lol9;"/>
</ssd:SystemStructureDescription>
"""


def test_entity_bomb_ssd_is_refused(tmp_path):
    bomb = tmp_path / "bomb.ssd"
    bomb.write_text(BILLION_LAUGHS)
    assert refused(bomb, tmp_path) == "bomb.ssd: XML with a DOCTYPE/entity declarations is refused"


def test_entity_bomb_in_utf16_is_refused_too(tmp_path):
    # in UTF-16 the bytes of "<!DOCTYPE" differ from those in UTF-8
    bomb = tmp_path / "bomb16.ssd"
    bomb.write_bytes(BILLION_LAUGHS.replace('version="1.0"?>', 'version="1.0" encoding="UTF-16"?>', 1).encode("utf-16"))
    assert refused(bomb, tmp_path) == "bomb16.ssd: XML with a DOCTYPE/entity declarations is refused"


def test_entity_bomb_inside_an_archive_is_refused(tmp_path):
    bomb = make_archive(tmp_path / "bomb.ssp", {SSD_NAME: BILLION_LAUGHS.encode()})
    assert refused(bomb, tmp_path) == "bomb.ssp: XML with a DOCTYPE/entity declarations is refused"


def test_malformed_xml_is_refused(tmp_path):
    broken = tmp_path / "broken.ssd"
    broken.write_text("<ssd:SystemStructureDescription><ssd:System></ssd:Sys>")
    message = refused(broken, tmp_path)
    assert message.startswith("broken.ssd: malformed XML (") and message.endswith(")")


def test_archive_without_system_structure_is_refused(fmus, tmp_path):
    bare = tmp_path / "bare.ssp"
    with zipfile.ZipFile(bare, "w") as zf:
        zf.write(fmus["gait"], "resources/gait.fmu")
    assert refused(bare, tmp_path) == "bare.ssp: no SystemStructure.ssd in the archive"


def test_not_a_zip_is_refused(tmp_path):
    fake = tmp_path / "fake.ssp"
    fake.write_text("not a zip")
    assert refused(fake, tmp_path).startswith("fake.ssp: not a readable zip archive")


def test_non_empty_workdir_is_refused(system, tmp_path):
    path = write_ssp(system, tmp_path / "swimmer.ssp")
    workdir = tmp_path / "work"
    workdir.mkdir()
    (workdir / "stale.txt").write_text("old")
    with pytest.raises(SSPError, match=r"^swimmer\.ssp: extraction folder .* is not empty$"):
        read_system(path, workdir)


def test_connection_to_a_missing_variable_names_it(system, tmp_path):
    good = write_ssp(system, tmp_path / "good.ssp")
    bad = replace_in_ssp(good, tmp_path / "x.ssp", 'endConnector="link[3].vx"', 'endConnector="link[3].vz"')
    message = refused(bad, tmp_path)
    assert message.startswith("x.ssp: component 'drag' (")
    assert "has no variable 'link[3].vz'" in message


def test_missing_fmu_is_refused(system, tmp_path):
    good = write_ssp(system, tmp_path / "good.ssp")
    bad = replace_in_ssp(good, tmp_path / "x.ssp", "", "", drop="resources/body.fmu")
    assert refused(bad, tmp_path) == "x.ssp: component 'body' refers to missing FMU 'resources/body.fmu'"


def test_missing_fmu_of_a_loose_ssd_is_refused(system, tmp_path):
    path = write_ssd(system, tmp_path / "x.ssd")
    system.components["body"].fmu.rename(tmp_path / "moved.fmu")
    try:
        message = refused(path, tmp_path)
    finally:
        (tmp_path / "moved.fmu").rename(system.components["body"].fmu)
    assert message.startswith("x.ssd: component 'body' refers to missing FMU '")
    assert message.endswith("BodyChain7Prescribed.fmu'")


def test_component_source_outside_the_archive_is_refused(system, fmus, tmp_path):
    good = write_ssp(system, tmp_path / "good.ssp")
    shutil.copy(fmus["body_chain"], tmp_path / "outside.fmu")  # exists, but must not be used
    bad = replace_in_ssp(good, tmp_path / "x.ssp", 'source="resources/body.fmu"', 'source="../../outside.fmu"')
    assert refused(bad, tmp_path) == ("x.ssp: component 'body': source '../../outside.fmu' points outside the archive")


def test_connection_to_the_system_boundary_is_refused(system, tmp_path):
    path = write_ssd(system, tmp_path / "x.ssd")
    text = path.read_text().replace('startElement="body" startConnector="link[1].vx"', 'startConnector="link[1].vx"', 1)
    path.write_text(text)
    assert refused(path, tmp_path) == (
        "x.ssd: connection 'link[1].vx -> drag.link[1].vx': connections to the system boundary are not supported"
    )


def test_nested_system_is_refused(system, tmp_path):
    path = write_ssd(system, tmp_path / "x.ssd")
    path.write_text(path.read_text().replace("<ssd:Elements>", '<ssd:Elements><ssd:System name="inner"/>', 1))
    assert refused(path, tmp_path) == (
        "x.ssd: nested system 'inner' is not supported; flatten it into the top-level system"
    )


def test_bad_parameter_value_names_file_and_variable(system, tmp_path):
    path = write_ssd(system, tmp_path / "x.ssd")
    path.write_text(path.read_text().replace('<ssv:Boolean value="true"/>', '<ssv:Boolean value="maybe"/>'))
    assert refused(path, tmp_path) == "x.ssd: drag.distributed: 'maybe' is not a valid Boolean"
