"""Application annotations (``System.annotations``): stored with a system in SSP files.

The engine never interprets them; these tests only check that they survive the files,
that what a file cannot hold is refused on writing, and that what others put in a file
is left alone on reading.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from orchestrator.errors import SSPError
from orchestrator.ssp import NS, SSD_NAME, list_parameter_sets, read_system, write_ssd, write_ssp
from orchestrator.ssp.common import MAX_ANNOTATIONS, MAX_PROPERTIES
from orchestrator.system import System

ROLES = {"body": "body", "environment": "drag", "note": 'tab\there, "quoted" <&> ü\nnext line'}
ANNOTATIONS = {"org.example.roles": ROLES, "urn:example:run": {"links": "7"}, "org.example.empty": {}}
SETTINGS = {"stop_time": "2.0", "step": "0.01"}


@pytest.fixture
def system(swimmer7) -> System:
    system = System("swimmer")
    system.add_component("body", swimmer7["body_chain"])
    system.add_component("drag", swimmer7["drag_model"])
    system.connect("body.link[*].vx", "drag.link[*].vx")
    system.annotations = {kind: dict(properties) for kind, properties in ANNOTATIONS.items()}
    return system


def test_annotations_survive_an_ssp_beside_settings_and_parameter_sets(system, tmp_path):
    path = write_ssp(system, tmp_path / "swimmer.ssp", SETTINGS, parameter_sets={"rough": {"drag.lambda_n": 1.0}})
    read, settings = read_system(path, tmp_path / "work")
    assert read.annotations == ANNOTATIONS
    assert settings == SETTINGS  # our own annotations are not the application's
    assert list_parameter_sets(path) == ["rough"]
    read_ssd(str(path))  # fmpy validates the SSD against the SSP schema


def test_annotations_survive_a_loose_ssd(system, tmp_path):
    path = write_ssd(system, tmp_path / "swimmer.ssd")
    read, settings = read_system(path, tmp_path / "unused")
    assert read.annotations == ANNOTATIONS and settings == {}


def test_each_annotation_holds_one_properties_element(system, tmp_path):
    with zipfile.ZipFile(write_ssp(system, tmp_path / "swimmer.ssp")) as zf:
        root = etree.fromstring(zf.read(SSD_NAME))
    annotations = root.findall("ssd:System/ssd:Annotations/ssc:Annotation", NS)
    assert {a.get("type"): dict(a.find("simuun:Properties", NS).attrib) for a in annotations} == ANNOTATIONS


def test_a_system_without_annotations_writes_none_and_reads_none(system, tmp_path):
    system.annotations = {}
    path = write_ssp(system, tmp_path / "plain.ssp")
    with zipfile.ZipFile(path) as zf:
        assert b"Annotations" not in zf.read(SSD_NAME)
    assert read_system(path, tmp_path / "work")[0].annotations == {}


@pytest.mark.parametrize(
    "annotations, message",
    [
        (
            {"org.example.roles": {"bad key": "x"}},
            "annotation 'org.example.roles' property name 'bad key' is not a valid XML attribute name",
        ),
        (
            {"org.example.roles": {"body\n": "x"}},
            "annotation 'org.example.roles' property name 'body\\n' is not a valid XML attribute name",
        ),
        (
            {"org.example.roles\n": {}},
            "annotation type 'org.example.roles\\n' is not valid (a letter, then up to "
            "255 letters, digits and '_.:/-')",
        ),
        (
            {"org.example.roles": {"xmlns:evil": "x"}},
            "annotation 'org.example.roles' property name 'xmlns:evil' is not a valid XML attribute name",
        ),
        (
            {"org.example.roles": {"body": "a\x01"}},
            "annotation 'org.example.roles' property body='a\\x01' holds characters XML cannot store",
        ),
        ({"org.example.roles": {"links": 7}}, "annotation 'org.example.roles' property links=7 is not text"),
        ({"org.example.roles": "body"}, "annotation 'org.example.roles' is not a mapping of keys to text"),
        (
            {"bad type\n": {}},
            "annotation type 'bad type\\n' is not valid (a letter, then up to 255 letters, digits and '_.:/-')",
        ),
        (
            {"org.simuun.master": {"stop_time": "1"}},
            "annotation type 'org.simuun.master' is simuun's own; choose another",
        ),
        (
            {f"org.example.a{i}": {} for i in range(MAX_ANNOTATIONS + 1)},
            f"{MAX_ANNOTATIONS + 1} annotations is more than the limit of {MAX_ANNOTATIONS}",
        ),
        (
            {"org.example.big": {f"k{i}": "" for i in range(MAX_PROPERTIES + 1)}},
            f"annotation 'org.example.big' has {MAX_PROPERTIES + 1} properties, "
            f"more than the limit of {MAX_PROPERTIES}",
        ),
    ],
)
def test_what_a_file_cannot_hold_is_refused_on_writing(system, tmp_path, annotations, message):
    system.annotations = annotations
    for write, name in ((write_ssp, "x.ssp"), (write_ssd, "x.ssd")):
        with pytest.raises(SSPError) as caught:
            write(system, tmp_path / name)
        assert str(caught.value) == f"{name}: {message}"
    assert list(tmp_path.iterdir()) == []


def with_annotations(system: System, tmp_path: Path, extra: str) -> Path:
    """A loose SSD of ``system`` (one master annotation) with ``extra`` annotations added."""
    system.annotations = {}
    path = write_ssd(system, tmp_path / "edited.ssd", SETTINGS)
    text = path.read_text()
    assert text.count("</ssd:Annotations>") == 1
    path.write_text(text.replace("</ssd:Annotations>", extra + "</ssd:Annotations>"))
    return path


def properties(kind: str, attributes: str = 'a="1"') -> str:
    return (
        f'<ssc:Annotation type="{kind}">'
        f'<simuun:Properties xmlns:simuun="urn:simuun:ssp:master:1" {attributes}/></ssc:Annotation>'
    )


def test_annotations_of_other_tools_are_ignored_on_reading(system, tmp_path):
    other = (
        '<ssc:Annotation type="com.other.tool"><o:Layout xmlns:o="urn:other" x="1"/></ssc:Annotation>'
        '<ssc:Annotation type="com.other.empty"/>'
    )
    path = with_annotations(system, tmp_path, other + properties("org.example.roles", 'body="body"'))
    read, settings = read_system(path, tmp_path / "unused")
    assert read.annotations == {"org.example.roles": {"body": "body"}}
    assert settings == SETTINGS


@pytest.mark.parametrize(
    "extra, message",
    [
        (properties("org.example.roles") * 2, "annotation 'org.example.roles' appears twice"),
        (
            "".join(properties(f"org.example.a{i}") for i in range(MAX_ANNOTATIONS + 1)),
            f"{MAX_ANNOTATIONS + 1} annotations is more than the limit of {MAX_ANNOTATIONS}",
        ),
        (
            properties("org.example.big", " ".join(f'k{i}=""' for i in range(MAX_PROPERTIES + 1))),
            f"annotation 'org.example.big' has {MAX_PROPERTIES + 1} properties, "
            f"more than the limit of {MAX_PROPERTIES}",
        ),
        (
            properties("bad&#10;type"),
            "annotation type 'bad\\ntype' is not valid (a letter, then up to 255 letters, digits and '_.:/-')",
        ),
    ],
)
def test_hostile_annotations_are_refused_on_reading(system, tmp_path, extra, message):
    path = with_annotations(system, tmp_path, extra)
    with pytest.raises(SSPError) as caught:
        read_system(path, tmp_path / "unused")
    assert str(caught.value) == f"edited.ssd: {message}"
