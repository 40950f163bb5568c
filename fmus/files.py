"""Reading the files that parameters name (a wall layout, a CPG configuration).

A parameter's value may come from a system file someone else wrote, so the file it
names is untrusted: it may be a device (``/dev/zero`` never ends), a FIFO or
``/dev/stdin`` (reading blocks until someone writes), huge, or a file that was never
meant for us (``/etc/passwd``). :func:`read_text` opens only regular files, without
blocking, and reads at most a bounded number of bytes; :func:`describe` tells what a
value is without repeating it, so that error messages never echo a file's content.
"""

from __future__ import annotations

import os
import stat

# Opening a FIFO for reading blocks until a writer appears; O_NONBLOCK returns at once
# (and is harmless on a regular file). O_NOCTTY: opening a terminal must not adopt it.
_OPEN_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)


def read_text(path: str | os.PathLike, where: str, max_bytes: int, error: type[Exception] = ValueError) -> str:
    """The UTF-8 text of the regular file ``path``, at most ``max_bytes`` long.

    Anything else (a folder, a device, a FIFO, a socket) is refused before a byte is
    read, and the size is checked on the opened file itself, so a file swapped in after
    the check cannot get through. Faults are ``error("<where>: <fault>")``: ``no such
    file``, ``not a regular file``, ``file too large (N bytes, at most M)``, ``not UTF-8
    text`` or ``cannot read: <reason>``; the file's content never appears in them.
    """
    try:
        # refuse what is not a regular file before opening it: opening a device may act
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise error(f"{where}: not a regular file")
        fd = os.open(path, _OPEN_FLAGS)
    except FileNotFoundError:
        raise error(f"{where}: no such file") from None
    except OSError as exc:
        raise error(f"{where}: cannot read: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "rb") as file:
            info = os.fstat(file.fileno())
            if not stat.S_ISREG(info.st_mode):
                raise error(f"{where}: not a regular file")
            if info.st_size > max_bytes:
                raise error(f"{where}: file too large ({info.st_size} bytes, at most {max_bytes})")
            data = file.read(max_bytes + 1)  # a file growing meanwhile is still bounded
    except OSError as exc:
        raise error(f"{where}: cannot read: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise error(f"{where}: file too large (more than {max_bytes} bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{where}: not UTF-8 text") from None


def describe(value: object) -> str:
    """What a parsed JSON value is, for an error message: numbers and literals as they
    are, text and containers only by their kind (they may hold anything)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return "text"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__
