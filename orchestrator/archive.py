"""Untrusted zip archives and XML: bounded unpacking and parsing without entities.

Archives and XML documents may come from anyone, so they are read defensively: no
member may leave the extraction folder, symbolic links are refused, the unpacked size,
the compression ratio and the number of members are bounded (counting the bytes
actually produced, not the sizes the archive claims), and XML with a DOCTYPE or entity
declarations is refused rather than expanded. Every fault is an :class:`ArchiveError`
whose one-line message starts with the name of the file at fault (the ``where`` the
caller gives, for XML).

Nothing here knows what the archive holds: SSP files (:mod:`orchestrator.ssp`) and FMUs
are both zip archives of XML and binaries.
"""

from __future__ import annotations

import contextlib
import stat
import zipfile
import zlib
from pathlib import Path, PureWindowsPath

from lxml import etree

from .errors import ArchiveError

# FMUs are zip files themselves and barely compress further, so a member that inflates
# more than 100-fold is almost surely a zip bomb.
MAX_UNPACKED_BYTES = 2 * 1024**3
MAX_MEMBERS = 10_000
MAX_COMPRESSION_RATIO = 100
MAX_XML_BYTES = 64 * 1024**2  # no system description is near this; refuse before parsing
_RATIO_FLOOR = 1024**2  # small members may compress well (text); judge only big ones
_CHUNK = 1024**2

# What the decompressors raise for a damaged member or a method zipfile lacks.
_CORRUPT = (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError)


# =====================================================================================
# XML
# =====================================================================================


def read_xml(path: Path, where: str) -> etree._Element:
    """Parse an XML file of at most :data:`MAX_XML_BYTES`, see :func:`parse_xml`."""
    try:
        size = path.stat().st_size
        if size > MAX_XML_BYTES:
            raise ArchiveError(f"{where}: {size} bytes of XML is more than the limit of {MAX_XML_BYTES}")
        data = path.read_bytes()
    except OSError as exc:
        raise ArchiveError(f"{where}: cannot be read ({exc.strerror or exc})") from exc
    return parse_xml(data, where)


# "<!DOCTYPE" and "<!ENTITY" as they appear in every encoding a parser may detect
# without a declaration: any ASCII-compatible one (the UTF-8 form), UTF-16 and UTF-32.
_DECLARATION_MARKERS = tuple(
    {
        marker.encode(codec)
        for marker in ("<!DOCTYPE", "<!ENTITY")
        for codec in ("utf-8", "utf-16-le", "utf-16-be", "utf-32-le", "utf-32-be")
    }
)


def parse_xml(data: bytes, where: str) -> etree._Element:
    """Parse untrusted XML: no DTD, no entity expansion, no network.

    A document with a DOCTYPE (which is where entities are declared) is refused
    outright, so an entity bomb is never expanded and no external entity is fetched.

    Raises
    ------
    ArchiveError
        ``"<where>: XML with a DOCTYPE/entity declarations is refused"`` or
        ``"<where>: malformed XML (...)"``.
    """
    refused = ArchiveError(f"{where}: XML with a DOCTYPE/entity declarations is refused")
    # test the bytes first, so that the parser never even reads the declarations
    if any(marker in data for marker in _DECLARATION_MARKERS):
        raise refused
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False, remove_comments=True, remove_pis=True
    )
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise ArchiveError(f"{where}: malformed XML ({' '.join(str(exc).split())})") from None
    docinfo = root.getroottree().docinfo
    if docinfo.doctype or docinfo.internalDTD is not None:  # an encoding the byte test missed
        raise refused
    return root


# =====================================================================================
# Zip archives
# =====================================================================================


def read_member(archive: Path, member: str, max_bytes: int = MAX_XML_BYTES) -> bytes:
    """One member of an untrusted zip, at most ``max_bytes`` of it, unpacking nothing else."""
    label = archive.name
    with _open_zip(archive) as zf:
        infos = [info for info in zf.infolist() if info.filename == member]
        if not infos:
            raise ArchiveError(f"{label}: no {member} in the archive")
        if len(infos) > 1:
            raise ArchiveError(f"{label}: member '{member}' appears twice")
        info = infos[0]
        _check_member(info, label)
        too_big = ArchiveError(f"{label}: member '{member}' is more than the limit of {max_bytes} bytes")
        if info.file_size > max_bytes:
            raise too_big
        try:
            with zf.open(info) as src:
                data = src.read(max_bytes + 1)  # the header may lie: count what comes out
        except (*_CORRUPT, OSError) as exc:
            raise _corrupt(label, member, exc) from exc
        if len(data) > max_bytes:
            raise too_big
        return data


def check_archive(
    archive: str | Path,
    *,
    max_unpacked_bytes: int = MAX_UNPACKED_BYTES,
    max_members: int = MAX_MEMBERS,
    max_ratio: float = MAX_COMPRESSION_RATIO,
) -> None:
    """Refuse an untrusted zip archive whose directory already gives it away.

    Unpacks nothing: the member names and the sizes the headers declare are checked as
    :func:`extract_archive` checks them first, so that a bad archive is refused when it
    is met (an FMU when a system is read) rather than when it is unpacked.
    """
    archive = Path(archive)
    with _open_zip(archive) as zf:
        _check_directory(zf.infolist(), archive.name, max_unpacked_bytes, max_members, max_ratio)


def extract_archive(
    archive: str | Path,
    workdir: str | Path,
    *,
    max_unpacked_bytes: int = MAX_UNPACKED_BYTES,
    max_members: int = MAX_MEMBERS,
    max_ratio: float = MAX_COMPRESSION_RATIO,
) -> Path:
    """Unpack an untrusted zip archive into ``workdir``.

    Every member name is checked before anything is written: absolute names, names
    with ``..`` or that resolve outside ``workdir``, symbolic links, encrypted and
    duplicate members are refused. While unpacking, the bytes actually produced are
    counted (the sizes in the archive's headers may lie).

    Parameters
    ----------
    archive
        The zip file.
    workdir
        An empty or not yet existing folder; created if needed.
    max_unpacked_bytes
        Limit on the total size of the unpacked members.
    max_members
        Limit on the number of members.
    max_ratio
        Limit on a member's unpacked size over its compressed size (zip bombs),
        applied to members larger than 1 MiB.

    Returns
    -------
    Path
        ``workdir``, resolved. On failure it may hold the members unpacked before the
        fault, but nothing is ever written outside it.
    """
    archive = Path(archive)
    label = archive.name
    root = _prepare_workdir(Path(workdir), label)
    with _open_zip(archive) as zf:
        members = zf.infolist()
        names = _check_directory(members, label, max_unpacked_bytes, max_members, max_ratio)
        targets = [_target(root, info, parts, label) for info, parts in zip(members, names)]
        unpacker = _Unpacker(zf, label, max_unpacked_bytes, max_ratio)
        for info, target in zip(members, targets):
            unpacker.unpack(info, target)
    return root


def verify_archive(
    archive: str | Path,
    *,
    max_unpacked_bytes: int = MAX_UNPACKED_BYTES,
    max_members: int = MAX_MEMBERS,
    max_ratio: float = MAX_COMPRESSION_RATIO,
) -> None:
    """Read every member of a zip archive through, writing nothing: refused as
    :func:`extract_archive` would refuse it, and when a member is damaged (its data do
    not match their CRC), which only reading it all can tell."""
    archive = Path(archive)
    with _open_zip(archive) as zf:
        members = zf.infolist()
        _check_directory(members, archive.name, max_unpacked_bytes, max_members, max_ratio)
        unpacker = _Unpacker(zf, archive.name, max_unpacked_bytes, max_ratio)
        for info in members:
            unpacker.unpack(info, None)


def unpacked_size(folder: Path) -> int:
    """Bytes in the files under ``folder`` (what an :func:`extract_archive` produced)."""
    return sum(path.stat().st_size for path in folder.rglob("*") if path.is_file() and not path.is_symlink())


def _open_zip(archive: Path) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as exc:
        raise ArchiveError(f"{archive.name}: not a readable zip archive ({exc})") from exc


def _check_member(info: zipfile.ZipInfo, label: str) -> None:
    """Refuse what no member may be, whatever its name: a symbolic link, encrypted."""
    if stat.S_ISLNK(info.external_attr >> 16):
        raise ArchiveError(f"{label}: member '{info.filename}' is a symbolic link")
    if info.flag_bits & 0x1:
        raise ArchiveError(f"{label}: member '{info.filename}' is encrypted")


def _corrupt(label: str, member: str, exc: Exception) -> ArchiveError:
    return ArchiveError(f"{label}: member '{member}' is corrupt or compressed in an unsupported way ({exc})")


def _prepare_workdir(workdir: Path, label: str) -> Path:
    # An empty folder: stale files from another archive must not stand in for missing ones
    workdir.mkdir(parents=True, exist_ok=True)
    if any(workdir.iterdir()):
        raise ArchiveError(f"{label}: extraction folder '{workdir}' is not empty")
    return workdir.resolve()


def _check_directory(
    members: list[zipfile.ZipInfo], label: str, max_unpacked_bytes: int, max_members: int, max_ratio: float
) -> list[tuple[str, ...]]:
    """Each member's path parts, refusing what the names and headers give away:
    too many members, unsafe or duplicate names, too much declared data, bombs."""
    if len(members) > max_members:
        raise ArchiveError(f"{label}: {len(members)} members is more than the limit of {max_members}")
    names, seen, declared = [], set(), 0
    for info in members:
        parts = _member_parts(info, label)
        if parts in seen:
            raise ArchiveError(f"{label}: member '{info.filename}' appears twice")
        seen.add(parts)
        names.append(parts)
        declared += info.file_size
        if declared > max_unpacked_bytes:
            raise _too_big(label, max_unpacked_bytes)
        _check_ratio(info, info.file_size, label, max_ratio)
    return names


def _member_parts(info: zipfile.ZipInfo, label: str) -> tuple[str, ...]:
    """The folders and file name of a member, refusing any name that could leave the
    extraction folder: absolute, with a drive, with ``..``, or with a NUL."""
    name = info.filename
    # backslashes separate folders for Windows, so treat them as separators here too
    parts = name.replace("\\", "/").split("/")
    if "\x00" in name or not name.strip("/\\"):
        raise ArchiveError(f"{label}: member {name!r} has an invalid name")
    if name.startswith(("/", "\\")) or PureWindowsPath(name).drive:
        raise ArchiveError(f"{label}: member '{name}' has an absolute path")
    if ".." in parts:
        raise ArchiveError(f"{label}: member '{name}' escapes the extraction folder")
    _check_member(info, label)
    return tuple(part for part in parts if part not in ("", "."))


def _target(root: Path, info: zipfile.ZipInfo, parts: tuple[str, ...], label: str) -> Path:
    """Where a member goes; resolving again guards against anything the names missed."""
    target = root.joinpath(*parts).resolve()
    if not target.is_relative_to(root) or target == root:
        raise ArchiveError(f"{label}: member '{info.filename}' escapes the extraction folder")
    return target


def _check_ratio(info: zipfile.ZipInfo, size: int, label: str, max_ratio: float) -> None:
    # the compressed size bounds what zipfile feeds the decompressor, so this ratio is real
    if size > _RATIO_FLOOR and size > max_ratio * max(info.compress_size, 1):
        raise ArchiveError(f"{label}: member '{info.filename}' inflates more than {max_ratio:g}-fold (a zip bomb?)")


def _too_big(label: str, limit: int) -> ArchiveError:
    return ArchiveError(f"{label}: unpacks to more than the limit of {limit} bytes")


class _Unpacker:
    """Copies members out of one archive, counting the bytes really produced."""

    def __init__(self, zf: zipfile.ZipFile, label: str, max_unpacked_bytes: int, max_ratio: float):
        self.zf, self.label = zf, label
        self.limit, self.max_ratio = max_unpacked_bytes, max_ratio
        self.total = 0  # bytes written so far

    def unpack(self, info: zipfile.ZipInfo, target: Path | None) -> None:
        """Copy a member to ``target``, or (None) only read it through."""
        if info.is_dir():
            if target is not None:
                target.mkdir(parents=True, exist_ok=True)
            return
        written = 0
        try:
            if target is not None:
                target.parent.mkdir(parents=True, exist_ok=True)
            with (
                self.zf.open(info) as src,
                open(target, "xb") if target is not None else contextlib.nullcontext() as dst,
            ):
                while chunk := src.read(_CHUNK):
                    written += len(chunk)
                    if self.total + written > self.limit:
                        raise _too_big(self.label, self.limit)
                    _check_ratio(info, written, self.label, self.max_ratio)
                    if dst is not None:
                        dst.write(chunk)
        except _CORRUPT as exc:
            self._discard(target)
            raise _corrupt(self.label, info.filename, exc) from exc
        except OSError as exc:
            self._discard(target)
            raise ArchiveError(
                f"{self.label}: member '{info.filename}' cannot be unpacked ({exc.strerror or exc})"
            ) from exc
        except ArchiveError:
            self._discard(target)  # do not leave a truncated bomb behind
            raise
        self.total += written

    @staticmethod
    def _discard(target: Path | None) -> None:
        if target is not None:
            target.unlink(missing_ok=True)
