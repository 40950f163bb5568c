"""The archive and XML layer on its own: it knows no SSP, and its faults are ArchiveErrors.

The hostile archives and XML themselves are tested through the SSP reader in
test_ssp.py; here, that the layer stands alone and that the SSP functions report its
faults as SSPErrors with the same one-line messages.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

import orchestrator.ssp as ssp
from orchestrator.archive import extract_archive, parse_xml, read_member, read_xml
from orchestrator.errors import ArchiveError, SSPError


def make_archive(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def test_any_zip_unpacks_into_an_empty_folder(tmp_path):
    archive = make_archive(tmp_path / "model.fmu", {"modelDescription.xml": b"<m/>", "resources/a.txt": b"a"})
    root = extract_archive(archive, tmp_path / "work")
    assert sorted(p.relative_to(root).as_posix() for p in root.rglob("*")) == [
        "modelDescription.xml",
        "resources",
        "resources/a.txt",
    ]


def test_faults_are_archive_errors_naming_the_file(tmp_path):
    evil = make_archive(tmp_path / "evil.fmu", {"../x": b""})
    with pytest.raises(ArchiveError) as caught:
        extract_archive(evil, tmp_path / "work")
    assert str(caught.value) == "evil.fmu: member '../x' escapes the extraction folder"
    assert not isinstance(caught.value, SSPError)  # nothing here is about SSP


def test_the_ssp_functions_report_them_as_ssp_errors_with_the_same_message(tmp_path):
    evil = make_archive(tmp_path / "evil.ssp", {"../x": b""})
    with pytest.raises(SSPError, match=r"^evil\.ssp: member '\.\./x' escapes the extraction folder$"):
        ssp.extract_ssp(evil, tmp_path / "work")
    with pytest.raises(SSPError, match=r"^x\.xml: XML with a DOCTYPE/entity declarations is refused$"):
        ssp.parse_xml(b"<!DOCTYPE x><x/>", "x.xml")


def test_one_member_is_read_within_its_limit(tmp_path):
    archive = make_archive(tmp_path / "a.zip", {"small.xml": b"<s/>", "big.bin": bytes(100)})
    assert read_member(archive, "small.xml") == b"<s/>"
    with pytest.raises(ArchiveError, match=r"^a\.zip: member 'big\.bin' is more than the limit of 99 bytes$"):
        read_member(archive, "big.bin", max_bytes=99)
    with pytest.raises(ArchiveError, match=r"^a\.zip: no missing\.xml in the archive$"):
        read_member(archive, "missing.xml")


def test_xml_is_parsed_without_declarations(tmp_path):
    assert parse_xml(b"<a><b/></a>", "a.xml")[0].tag == "b"
    with pytest.raises(ArchiveError, match=r"^a\.xml: malformed XML \(.*\)$"):
        parse_xml(b"<a>", "a.xml")
    with pytest.raises(ArchiveError, match=r"^gone\.xml: cannot be read \(.*\)$"):
        read_xml(tmp_path / "gone.xml", "gone.xml")
