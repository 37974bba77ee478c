"""Error types shared by every layer.

Each error carries a one-line message that names the file, field, channel,
sample or constraint at fault; the CLI prints it and exits with status 2.
:func:`refuse_overwrite` and :func:`atomic_write` (together: :func:`write_file`) are the
file rules of every writer: a user's file is replaced only with ``--force``, and only by a
complete one; missing folders are created; a failure to write is one line naming the file.
:func:`written_together` makes a run's files (tables and figures) replace the earlier ones
together or not at all.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path


class ArmrobotError(Exception):
    """Base class of the errors a user can cause with bad input."""


class DescriptionError(ArmrobotError):
    """A model description (or parameter set) is malformed or inconsistent."""


class AssemblyError(ArmrobotError):
    """The loop constraints cannot be satisfied at the requested configuration."""


class TrialError(ArmrobotError):
    """A trial file is malformed, lacks a channel or holds invalid samples."""


class ArmrobotWarning(UserWarning):
    """Input that is accepted but looks wrong (e.g. a sample rate low for the smoothing cut-off);
    the CLI prints it as one ``armrobot: warning:`` line naming the file."""


class OutputExistsError(ArmrobotError):
    """An output file exists and overwriting it was not requested."""


class OutputError(ArmrobotError):
    """An output cannot be written: no permission, a file where a folder should be, a full disk."""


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
    it was. `path`'s missing folders are created; a failure of its own (the folder, the
    temporary, the rename) is one :class:`OutputError` line naming `path`; refusing an existing
    `path` is the caller's (:func:`refuse_overwrite`). The temporary's name ends with `suffix`
    (for writers that tell the format by the extension). Inside :func:`written_together`, the
    rename waits for the end of that block."""
    outputs = _OUTPUTS.get()
    if outputs is None:
        with written_together() as outputs:
            yield outputs.temporary(Path(path), suffix)
        return
    temporary = outputs.temporary(Path(path), suffix)
    try:
        yield temporary
    except BaseException:
        outputs.drop(temporary)  # a failed file of a set is never renamed with the others
        raise


class _Outputs:
    """The files of one :func:`written_together` block: (temporary, final path) pairs."""

    def __init__(self) -> None:
        self.staged: list[tuple[Path, Path]] = []

    def temporary(self, path: Path, suffix: str) -> Path:
        make_folder(path.parent, path)
        with writing(path):
            handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
            os.close(handle)
        self.staged.append((Path(name), path))
        return Path(name)

    def drop(self, temporary: Path) -> None:
        self.staged = [(t, p) for t, p in self.staged if t != temporary]
        temporary.unlink(missing_ok=True)

    def commit(self) -> None:
        mode = 0o666 & ~_umask()
        for temporary, path in self.staged:
            with writing(path):
                temporary.chmod(mode)
                temporary.replace(path)  # the complete file or none: nothing half-written under the user's name

    def discard(self) -> None:
        for temporary, _ in self.staged:
            temporary.unlink(missing_ok=True)


_OUTPUTS: contextvars.ContextVar[_Outputs | None] = contextvars.ContextVar("armrobot_outputs", default=None)


@contextlib.contextmanager
def written_together() -> Iterator["_Outputs"]:
    """Every file written in the block through :func:`atomic_write` (so :func:`write_file`) goes
    to a temporary beside it, and all are renamed to their names only when the block ends
    without error: a run's outputs (tables, figures) replace an earlier run's together or not at
    all, so a failed write never leaves new tables beside old figures. A block inside another
    is part of the outer one."""
    outer = _OUTPUTS.get()
    if outer is not None:
        yield outer
        return
    outputs = _Outputs()
    token = _OUTPUTS.set(outputs)
    try:
        yield outputs
        _OUTPUTS.reset(token)
        token = None
        outputs.commit()
    finally:
        if token is not None:
            _OUTPUTS.reset(token)
        outputs.discard()


def write_file(path: str | Path, write: Callable[[Path], object], force: bool = False, suffix: str = "") -> Path:
    """Write `path` through `write(temporary)` (:func:`atomic_write`): an existing `path` needs
    `force` (:func:`refuse_overwrite`), its missing folders are created, and a failure to write
    (an OSError of `write` too) is one :class:`OutputError` line naming `path`; returns `path`."""
    path = Path(path)
    refuse_overwrite(path, force)
    with atomic_write(path, suffix) as temporary, writing(path):
        write(temporary)
    return path


def make_folder(folder: Path, output: str | Path | None = None) -> None:
    """Create `folder` and its missing parents for `output` (default: the folder itself); a file
    in their place, or any other failure, is one OutputError line naming `output`."""
    output = folder if output is None else output
    check_folder(folder, output)
    with writing(output):
        folder.mkdir(parents=True, exist_ok=True)


def check_folder(folder: Path, output: str | Path | None = None) -> None:
    """Refuse, before any work and without creating anything, a `folder` that cannot be made:
    a file in its place or in a parent's, or a nearest existing folder not writable."""
    output = folder if output is None else output
    existing = next((p for p in (folder, *folder.parents) if p.exists()), folder)
    if existing.exists() and not existing.is_dir():
        raise OutputError(f"{output}: cannot write: {existing} is a file, not a folder")
    if existing != folder and not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(f"{output}: cannot write: no permission to create folders in {existing}")


def check_output_file(path: str | Path, force: bool) -> None:
    """Refuse, before any work, an output file that would be refused after it: an existing one
    without `force` (:func:`refuse_overwrite`), or one whose folder cannot be made."""
    path = Path(path)
    refuse_overwrite(path, force)
    check_folder(path.parent, path)


def check_out_folder(out: Path) -> None:
    """Refuse, before any work and without creating anything, a batch command's ``--out`` folder
    `out` that cannot be one: a file at `out` itself, or what :func:`check_folder` refuses."""
    if out.exists() and not out.is_dir():
        raise ArmrobotError(f"--out {out}: is a file, not a folder")
    check_folder(out, f"--out {out}")


@contextlib.contextmanager
def writing(path: Path) -> Iterator[None]:
    """Turn an OSError of the block (writing `path`) into one OutputError line naming `path`."""
    try:
        yield
    except OSError as e:
        raise OutputError(f"{path}: cannot write: {e.strerror or e}") from None


def _umask() -> int:
    """The process's file-creation mask (read by setting it, then set back at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
