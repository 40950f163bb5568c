"""Writing files safely where many runs share a machine.

Every file is written under a unique temporary name beside its target and then renamed
over it: a reader never sees half a file, two runs writing the same target never mix
their bytes (the last rename wins), and a failed write leaves any old file intact.
"""

from __future__ import annotations

import contextlib
import os
import uuid
from collections.abc import Callable
from pathlib import Path

from .errors import SimuunError


class OutputError(SimuunError):
    """A result, system or FMU file that could not be written."""


def write_atomically(path: str | os.PathLike[str], write: Callable[[Path], object]) -> Path:
    """Have ``write(tmp)`` create a file at ``tmp``, then rename it to ``path``.

    ``tmp`` is a fresh name in the folder of ``path`` (created if needed), so the rename
    is atomic. The file is created by ``write`` itself, so it gets the usual permissions.

    Raises
    ------
    OutputError
        ``"<path>: cannot be written (<reason>)"`` when the write or the rename fails;
        the reason names the file at fault when that is another one (a file ``write``
        copies from, say). The temporary file never stays behind.
    """
    path = Path(path)
    # hidden, unique, and with the target's suffix, which some writers read the format from
    tmp = path.with_name(f".{path.stem}.{uuid.uuid4().hex[:12]}.part{path.suffix}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        # the temporary name means nothing to the user; any other file is the culprit
        culprit = f": {exc.filename}" if exc.filename and Path(exc.filename) != tmp else ""
        raise OutputError(f"{path}: cannot be written ({exc.strerror or exc}{culprit})") from exc
    finally:
        # gone once renamed; and a failure to clean up must not hide the fault above
        with contextlib.suppress(OSError):
            tmp.unlink()
    return path
