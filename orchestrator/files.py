"""Writing files safely where many runs share a machine.

Every file is written under a unique temporary name beside its target and then renamed
over it: a reader never sees half a file, two runs writing the same target never mix
their bytes (the last rename wins), and a failed write leaves any old file intact.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path

from .errors import SimuunError


class OutputError(SimuunError):
    """A result, system or FMU file that could not be written."""


def write_atomically(path: str | os.PathLike, write: Callable[[Path], None]) -> Path:
    """Have ``write(tmp)`` create a file at ``tmp``, then rename it to ``path``.

    ``tmp`` is a fresh name in the folder of ``path`` (created if needed), so the rename
    is atomic. Raises :class:`OutputError` naming ``path`` when the write or the rename
    fails; the temporary file never stays behind.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.part")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputError(f"{path}: cannot be written ({exc.strerror or exc})") from exc
    finally:
        tmp.unlink(missing_ok=True)
    return path
