"""Writing output files so that a crash or a planted link can never leave a
half-written or misdirected file (the one way every command writes files).

A file is written to a private temporary file created with ``O_EXCL`` in
the target's own folder (``tempfile.mkstemp``: an unpredictable name, so a
symlink planted beside the target is never followed), flushed and fsync'd,
then moved over the target with ``os.replace`` (atomic on POSIX). On any
failure the temporary file is removed and the target is left as it was.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Union

from .errors import InputError

PathLike = Union[str, "os.PathLike[str]"]

# Read once at import: setting and restoring the umask around each write would
# open a window in which another thread's new files get mode 0666.
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def _check_target(target: Path) -> None:
    parent = target.parent
    if not parent.exists():
        raise InputError(f"{target}: folder {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise InputError(f"{target}: {str(parent)!r} is not a folder")
    if target.is_dir():
        raise InputError(f"{target}: is a folder, not a file")


def atomic_write_bytes(path: PathLike, data: bytes) -> None:
    """Replace ``path`` with ``data`` in one step (see the module docstring)."""
    target = Path(path)
    _check_target(target)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=str(target.parent))
    except OSError as exc:
        raise InputError(f"{target}: cannot write here ({exc.strerror})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            # mkstemp makes the file 0600; outputs get the usual mode under the umask
            # (set on the open file, not by name: the name could be swapped meanwhile).
            os.fchmod(fh.fileno(), 0o666 & ~_UMASK)
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise InputError(f"{target}: cannot write ({exc.strerror or exc})") from None
        raise


def atomic_write_text(path: PathLike, text: str) -> None:
    """``atomic_write_bytes`` of UTF-8 text with '\\n' line ends."""
    atomic_write_bytes(path, text.encode("utf-8"))


def fsync_dir(path: PathLike) -> None:
    """Make a rename or a new file in ``path`` durable (best effort)."""
    try:
        fd = os.open(str(path), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
