"""Parameter sets as .ssv files: several per system, stored in the .ssp, chosen at run time."""

from __future__ import annotations

import zipfile
from dataclasses import fields
from pathlib import Path

import pytest
from fmpy.ssp.ssd import read_ssd
from fmpy.ssp.ssd import read_ssv as fmpy_read_ssv
from lxml import etree

import orchestrator.ssp.read as ssp_read
from orchestrator.errors import SSPError
from orchestrator.settings import MasterSettings
from orchestrator.ssp import (
    NS,
    SSD_NAME,
    list_parameter_sets,
    read_ssv,
    read_system,
    write_ssd,
    write_ssp,
    write_ssv,
    write_ssv_for,
)
from orchestrator.system import System
from simuun.swimmers import Swimmer

# the bound values differ from both sets, so that a set visibly wins
BOUND = {"lambda_t": 3.0, "lambda_n": 3.0, "distributed": False}
SETS = {
    "smooth": {"drag.lambda_t": 1, "drag.lambda_n": 10},
    "rough": {"drag.lambda_t": 10, "drag.lambda_n": 1, "drag.distributed": True},
}


@pytest.fixture
def system(fmu_dir) -> System:
    return Swimmer(lambda_t=3.0, lambda_n=3.0, distributed_drag=False, coupling="separate").system(fmu_dir)


@pytest.fixture
def swimmer_ssp(system, tmp_path) -> Path:
    return write_ssp(system, tmp_path / "swimmer.ssp", {"stop_time": 2.0}, parameter_sets=SETS)


def drag_values(system: System) -> dict:
    """The drag values that matter here, with their types."""
    values = system.components["drag"].values
    return {k: (type(values[k]), values[k]) for k in BOUND}


def typed(values: dict) -> dict:
    return {k: (type(v), v) for k, v in values.items()}


# -- writing and listing -------------------------------------------------------------


def test_sets_are_stored_as_ssv_files_and_listed_in_our_annotation(swimmer_ssp):
    with zipfile.ZipFile(swimmer_ssp) as zf:
        assert {"resources/smooth.ssv", "resources/rough.ssv"} <= set(zf.namelist())
        root = etree.fromstring(zf.read(SSD_NAME))
        rough = etree.fromstring(zf.read("resources/rough.ssv"))
    entries = root.findall(
        "ssd:System/ssd:Annotations/ssc:Annotation[@type='org.simuun.parameter-sets']"
        "/simuun:ParameterSets/simuun:ParameterSet",
        NS,
    )
    assert [(e.get("name"), e.get("source")) for e in entries] == [
        ("smooth", "resources/smooth.ssv"),
        ("rough", "resources/rough.ssv"),
    ]
    # typed as the FMU declares, whatever Python type was given
    kinds = {
        p.get("name"): (etree.QName(p[0]).localname, p[0].get("value"))
        for p in rough.iterfind("ssv:Parameters/ssv:Parameter", NS)
    }
    assert kinds == {
        "drag.lambda_t": ("Real", "10.0"),
        "drag.lambda_n": ("Real", "1.0"),
        "drag.distributed": ("Boolean", "true"),
    }
    # not bound: other tools, and we without being asked, run the bound values
    assert "rough.ssv" not in etree.tostring(root.find("ssd:System/ssd:Elements", NS)).decode()
    assert root.find(".//ssd:ParameterBinding[@source]", NS) is None


def test_list_parameter_sets_gives_both_in_order(swimmer_ssp):
    assert list_parameter_sets(swimmer_ssp) == ["smooth", "rough"]


def test_list_parameter_sets_reads_only_the_ssd(swimmer_ssp, tmp_path, monkeypatch):
    def no_unpacking(*args, **kwargs):
        raise AssertionError("list_parameter_sets must not unpack the archive")

    # every unpacking of the SSP reader goes through this name; show that it does first
    monkeypatch.setattr(ssp_read, "extract_archive", no_unpacking)
    with pytest.raises(AssertionError, match="must not unpack"):
        read_system(swimmer_ssp, tmp_path / "work")
    assert list_parameter_sets(swimmer_ssp) == ["smooth", "rough"]


def test_a_file_without_sets_lists_none(system, tmp_path):
    assert list_parameter_sets(write_ssp(system, tmp_path / "plain.ssp")) == []
    assert list_parameter_sets(write_ssd(system, tmp_path / "plain.ssd")) == []


def test_fmpy_validates_the_ssp_with_sets_and_the_ssv_files(swimmer_ssp):
    ssd = read_ssd(str(swimmer_ssp))  # validates the SSD, our two annotations included
    assert [e.name for e in ssd.system.elements] == ["gait", "body", "drag"]
    rough = fmpy_read_ssv(str(swimmer_ssp), "resources/rough.ssv")  # validates the SSV
    assert {p.name: (p.type, p.value) for p in rough.parameters} == {
        "drag.lambda_t": ("Real", "10.0"),
        "drag.lambda_n": ("Real", "1.0"),
        "drag.distributed": ("Boolean", "true"),
    }


# -- choosing a set at run time ------------------------------------------------------


def test_without_a_set_the_bound_values_stand(swimmer_ssp, tmp_path):
    read, settings = read_system(swimmer_ssp, tmp_path / "work")
    assert drag_values(read) == typed(BOUND)
    assert settings == {"stop_time": "2.0"}


@pytest.mark.parametrize(
    "name, expected",
    [
        ("smooth", {"lambda_t": 1.0, "lambda_n": 10.0, "distributed": False}),
        ("rough", {"lambda_t": 10.0, "lambda_n": 1.0, "distributed": True}),
    ],
)
def test_a_chosen_set_wins_over_the_bound_values(swimmer_ssp, tmp_path, name, expected):
    read, settings = read_system(swimmer_ssp, tmp_path / "work", parameter_set=name)
    assert drag_values(read) == typed(expected)
    assert read.components["body"].values["link[3].mass"] == Swimmer().link_mass  # the rest stands
    assert settings == {"stop_time": "2.0"}


def test_an_external_ssv_file_works(system, swimmer_ssp, tmp_path):
    external = write_ssv_for(
        system,
        {"drag.lambda_n": "20", "drag.distributed": 1, "body.link[*].mass": 0.25},
        tmp_path / "sets" / "stiff.ssv",
    )
    values = read_ssv(external)
    assert values["drag.lambda_n"] == "20.0" and values["drag.distributed"] == "true"
    assert values["body.link[7].mass"] == "0.25" and "body.link[*].mass" not in values  # expanded
    fmpy_read_ssv(str(external))  # schema-valid

    for choice, work in ((external, "w1"), (str(external), "w2")):  # a Path, or text with a dot
        read, _ = read_system(swimmer_ssp, tmp_path / work, parameter_set=choice)
        assert drag_values(read) == typed({"lambda_t": 3.0, "lambda_n": 20.0, "distributed": True})
        assert read.components["body"].values["link[5].mass"] == 0.25


def test_write_ssv_types_values_as_told_or_by_their_python_type(tmp_path):
    path = write_ssv(
        {"a.x": 1, "a.on": True, "a.name": "wave", "a.r": 0.1},
        tmp_path / "plain.ssv",
        types={"a.x": "Real", "a.on": "Boolean", "a.name": "String", "a.r": "Real"},
    )
    guessed = write_ssv({"a.n": 3, "a.on": False, "a.r": 1 / 3, "a.s": "x y"}, tmp_path / "guessed.ssv")
    assert read_ssv(path) == {"a.x": "1.0", "a.on": "true", "a.name": "wave", "a.r": "0.1"}
    assert read_ssv(guessed) == {"a.n": "3", "a.on": "false", "a.r": repr(1 / 3), "a.s": "x y"}
    root = etree.fromstring(guessed.read_bytes())
    assert root.get("name") == "guessed"
    assert [etree.QName(p[0]).localname for p in root.iterfind(".//ssv:Parameter", NS)] == [
        "Integer",
        "Boolean",
        "Real",
        "String",
    ]
    fmpy_read_ssv(str(path))
    with pytest.raises(SSPError, match=r"^plain\.ssv: no type given for parameter 'a\.y'$"):
        write_ssv({"a.y": 1}, tmp_path / "plain.ssv", types={"a.x": "Real"})
    with pytest.raises(SSPError, match=r"^plain\.ssv: parameter 'a\.x' has type 'Double'"):
        write_ssv({"a.x": 1}, tmp_path / "plain.ssv", types={"a.x": "Double"})
    with pytest.raises(SSPError, match=r"^plain\.ssv: a\.x: 'fast' is not a valid Real$"):
        write_ssv({"a.x": "fast"}, tmp_path / "plain.ssv", types={"a.x": "Real"})
    assert read_ssv(path)["a.x"] == "1.0"  # failed writes left the file alone


def test_loose_ssd_keeps_its_sets_beside_it(system, tmp_path):
    path = write_ssd(system, tmp_path / "systems" / "swimmer.ssd", parameter_sets=SETS)
    assert sorted(p.name for p in path.parent.iterdir()) == ["swimmer.rough.ssv", "swimmer.smooth.ssv", "swimmer.ssd"]
    assert list_parameter_sets(path) == ["smooth", "rough"]
    read, _ = read_system(path, tmp_path / "unused", parameter_set="rough")
    assert drag_values(read) == typed({"lambda_t": 10.0, "lambda_n": 1.0, "distributed": True})
    assert not (tmp_path / "unused").exists()


# -- faults ----------------------------------------------------------------------------


def test_an_unknown_set_name_lists_the_sets_there_are(swimmer_ssp, system, tmp_path):
    with pytest.raises(SSPError) as caught:
        read_system(swimmer_ssp, tmp_path / "w1", parameter_set="wavy")
    assert str(caught.value) == "swimmer.ssp: no parameter set 'wavy'; the file has: smooth, rough"
    plain = write_ssp(system, tmp_path / "plain.ssp")
    with pytest.raises(SSPError) as caught:
        read_system(plain, tmp_path / "w2", parameter_set="rough")
    assert str(caught.value) == "plain.ssp: no parameter set 'rough'; the file has none"


def test_writing_a_set_for_unknown_variables_names_them_all(system, tmp_path):
    bad = {"rough": {"drag.lambda_x": 1.0, "drag.lambda_n": 1.0, "fin.area": 2.0}}
    with pytest.raises(SSPError) as caught:
        write_ssp(system, tmp_path / "x.ssp", parameter_sets=bad)
    assert str(caught.value) == (
        "x.ssp: parameter set 'rough': parameters 'drag.lambda_x', 'fin.area' match no variable"
    )
    with pytest.raises(SSPError) as caught:
        write_ssv_for(system, {"drag.lambda_x": 1.0}, tmp_path / "x.ssv")
    assert str(caught.value) == (
        "x.ssv: component 'drag' (DragModel7.fmu) has no variable 'lambda_x'; did you mean 'lambda_t'?"
    )
    with pytest.raises(SSPError, match=r"^x\.ssv: no component named 'fin' \(components: .*\)$"):
        write_ssv_for(system, {"fin.area": 1.0}, tmp_path / "x.ssv")
    assert not (tmp_path / "x.ssp").exists() and not (tmp_path / "x.ssv").exists()


def test_a_set_may_not_set_an_output(system, tmp_path):
    with pytest.raises(
        SSPError,
        match=r"^x\.ssv: 'body\.link\[1\]\.vx' is an output; "
        r"only parameters and inputs can be set$",
    ):
        write_ssv_for(system, {"body.link[1].vx": 1.0}, tmp_path / "x.ssv")


def test_applying_a_set_with_unknown_variables_names_the_file_and_them(swimmer_ssp, tmp_path):
    external = write_ssv({"drag.lambda_x": 1.0, "drag.lambda_n": 2.0, "gait.speed": 3.0}, tmp_path / "typo.ssv")
    with pytest.raises(SSPError) as caught:
        read_system(swimmer_ssp, tmp_path / "work", parameter_set=external)
    assert str(caught.value) == "typo.ssv: parameters 'drag.lambda_x', 'gait.speed' match no variable"


def test_a_bad_value_in_a_stored_set_names_the_archive_and_member(swimmer_ssp, tmp_path):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(swimmer_ssp) as src, zipfile.ZipFile(bad, "w") as out:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "resources/rough.ssv":
                data = data.replace(b'value="true"', b'value="maybe"')
            out.writestr(item, data)
    with pytest.raises(SSPError) as caught:
        read_system(bad, tmp_path / "work", parameter_set="rough")
    assert str(caught.value) == "bad.ssp: resources/rough.ssv: drag.distributed: 'maybe' is not a valid Boolean"


def test_a_missing_external_file_is_named(swimmer_ssp, tmp_path):
    with pytest.raises(SSPError, match=r"^nowhere\.ssv: no such parameter set file$"):
        read_system(swimmer_ssp, tmp_path / "work", parameter_set=str(tmp_path / "nowhere.ssv"))


@pytest.mark.parametrize("name", ["../evil", "a/b", "a.b", "", "-rough", "CON", "nul", "x" * 65, "é", 3, "rough\n"])
def test_set_names_must_be_safe_file_names(system, tmp_path, name):
    with pytest.raises(SSPError, match=r"^x\.ssp: parameter set name .* is not a safe file name"):
        write_ssp(system, tmp_path / "x.ssp", parameter_sets={name: {"drag.lambda_n": 1.0}})


def test_set_names_must_differ_in_more_than_case(system, tmp_path):
    with pytest.raises(SSPError, match=r"^x\.ssp: parameter set names 'Rough' and 'rough' differ only in case$"):
        write_ssp(system, tmp_path / "x.ssp", parameter_sets={"Rough": {}, "rough": {}})


def edited_ssd(source: Path, target: Path, old: bytes, new: bytes) -> Path:
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as out:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == SSD_NAME:
                assert old in data
                data = data.replace(old, new)
            out.writestr(item, data)
    return target


def test_a_listed_set_outside_the_archive_is_refused(swimmer_ssp, tmp_path):
    (tmp_path / "outside.ssv").write_bytes(write_ssv({"drag.lambda_n": 5.0}, tmp_path / "o.ssv").read_bytes())
    bad = edited_ssd(swimmer_ssp, tmp_path / "x.ssp", b'source="resources/rough.ssv"', b'source="../../outside.ssv"')
    with pytest.raises(SSPError) as caught:
        read_system(bad, tmp_path / "jail" / "work", parameter_set="rough")
    assert str(caught.value) == "x.ssp: parameter set 'rough': source '../../outside.ssv' points outside the archive"


def test_a_set_listed_twice_is_refused(swimmer_ssp, tmp_path):
    bad = edited_ssd(swimmer_ssp, tmp_path / "x.ssp", b'name="smooth"', b'name="rough"')
    with pytest.raises(SSPError, match=r"^x\.ssp: parameter set 'rough' is listed twice$"):
        list_parameter_sets(bad)


def test_a_listed_set_with_a_bad_name_is_refused(swimmer_ssp, tmp_path):
    bad = edited_ssd(swimmer_ssp, tmp_path / "x.ssp", b'name="smooth"', b'name="a&#10;b"')
    with pytest.raises(SSPError) as caught:
        list_parameter_sets(bad)
    assert str(caught.value) == "x.ssp: listed parameter set name 'a\\nb' is not valid"


def test_list_parameter_sets_reads_defensively(tmp_path):
    bomb = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(bomb, "w") as zf:
        zf.writestr(SSD_NAME, '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "a">]><x>&a;</x>')
    with pytest.raises(SSPError, match=r"^bomb\.ssp: XML with a DOCTYPE/entity declarations is refused$"):
        list_parameter_sets(bomb)
    bare = tmp_path / "bare.ssp"
    with zipfile.ZipFile(bare, "w") as zf:
        zf.writestr("resources/x.ssv", "<x/>")
    with pytest.raises(SSPError, match=r"^bare\.ssp: no SystemStructure\.ssd in the archive$"):
        list_parameter_sets(bare)
    with pytest.raises(SSPError, match=r"^missing\.ssp: no such file$"):
        list_parameter_sets(tmp_path / "missing.ssp")


def test_read_ssv_refuses_what_is_not_a_parameter_set(tmp_path):
    wrong = tmp_path / "wrong.ssv"
    wrong.write_text('<x xmlns="urn:other"/>')
    with pytest.raises(SSPError, match=r"^wrong\.ssv: not an SSP parameter set"):
        read_ssv(wrong)
    twice = write_ssv({"a.x": 1.0}, tmp_path / "twice.ssv")
    text = twice.read_text()
    start, end = text.index("<ssv:Parameter "), text.index("</ssv:Parameters>")
    twice.write_text(text[:end] + text[start:end] + text[end:])
    with pytest.raises(SSPError, match=r"^twice\.ssv: parameter 'a\.x' is given twice$"):
        read_ssv(twice)


# -- master settings -----------------------------------------------------------------

FULL = MasterSettings(
    stop_time=3,
    step=0.02,
    start_time=0.5,
    algorithm="gauss-seidel",
    output_interval=0.04,
    extrapolation="quadratic",
    predict="body.link[*].fx body.link[*].fy",
    iterations=5,
    coupling_tolerance=1e-7,
    acceleration="relaxation",
    relaxation=0.7,
    implicitness=1.0,
    on_divergence="reduce",
    adaptive=True,
    tolerance=1e-5,
    min_step=1e-5,
    max_step=0.1,
    loop_iterations=50,
    stop_when="body.x",
)


def test_every_master_setting_round_trips(system, tmp_path):
    defaults = MasterSettings()
    assert all(getattr(FULL, f.name) != getattr(defaults, f.name) for f in fields(MasterSettings))
    stored = FULL.as_dict()
    assert set(stored) == {f.name for f in fields(MasterSettings)}
    for n, path in enumerate(
        (
            write_ssp(system, tmp_path / "full.ssp", stored, parameter_sets=SETS),
            write_ssd(system, tmp_path / "full.ssd", stored),
            write_ssp(system, tmp_path / "object.ssp", FULL),
        )
    ):  # the object itself too
        _, settings = read_system(path, tmp_path / f"work{n}")
        assert settings == stored
        assert MasterSettings.from_dict(settings) == FULL
    read_ssd(str(tmp_path / "full.ssp"))  # still schema-valid


def test_awkward_setting_text_survives_exactly(system, tmp_path):
    predict = "  body.link[*].fx\tbody.link[*].fy\n drag.*  <&>\"' "
    path = write_ssp(system, tmp_path / "x.ssp", {"stop_time": "1", "predict": predict})
    _, settings = read_system(path, tmp_path / "work")
    assert settings == {"stop_time": "1", "predict": predict}
    with pytest.raises(SSPError, match=r"^y\.ssp: setting predict='a\\x01' holds characters XML cannot store$"):
        write_ssp(system, tmp_path / "y.ssp", {"predict": "a\x01"})
