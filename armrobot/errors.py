"""Error types shared by every layer.

Each error carries a one-line message that names the file, field, channel,
sample or constraint at fault; the CLI prints it and exits with status 2.
"""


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
