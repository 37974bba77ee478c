"""Error types shared by every layer.

Each error carries a one-line message that names the file, field, channel,
sample or constraint at fault; the CLI prints it and exits with status 2.
:func:`refuse_overwrite` and :func:`atomic_write` are the file rules of every writer: a
user's file is replaced only with ``--force``, and only by a complete one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


class ArmrobotError(Exception):
    """Base class of the errors a user can cause with bad input."""


class DescriptionError(ArmrobotError):
    """A model description (or parameter set) is malformed or inconsistent."""


class AssemblyError(ArmrobotError):
    """The loop constraints cannot be satisfied at the requested configuration."""


class TrialError(ArmrobotError):
    """A trial file is malformed, lacks a channel or holds invalid samples."""


class OutputExistsError(ArmrobotError):
    """An output file exists and overwriting it was not requested."""


def refuse_overwrite(path, force: bool) -> None:
    """Raise OutputExistsError if `path` is a folder, or an existing file and not `force`."""
    if path.is_dir():
        raise OutputExistsError(f"{path}: is a folder, not a file name")
    if path.exists() and not force:
        raise OutputExistsError(f"{path}: exists; use --force to overwrite")


@contextlib.contextmanager
def atomic_write(path: str | Path, suffix: str = "") -> Iterator[Path]:
    """A temporary file beside `path` (same folder, so the rename is atomic) for the block to
    write; when the block ends without error it gets the user's umask permissions (a
    temporary file is private) and replaces `path`, else it is removed and `path` is left as
    it was. `path`'s folder is created if needed; refusing an existing `path` is the
    caller's (:func:`refuse_overwrite`). The temporary's name ends with `suffix` (for writers
    that tell the format by the extension)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        temporary.chmod(0o666 & ~_umask())
        temporary.replace(path)  # the complete file or none: nothing half-written under the user's name
    finally:
        temporary.unlink(missing_ok=True)


def _umask() -> int:
    """The process's file-creation mask (read by setting it, then set back at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
