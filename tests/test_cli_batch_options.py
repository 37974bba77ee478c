"""--jobs and --dask: declared once for the batch commands, the same option everywhere."""

from __future__ import annotations

import pytest

from armrobot.cli import parser

BATCH = ("verify", "sweep", "replay")


def _options(command: str) -> dict:
    """{option string: (default, help)} of a subcommand's --jobs and --dask."""
    sub = next(a for a in parser()._subparsers._group_actions if a.choices)
    return {o: (a.default, a.help) for a in sub.choices[command]._actions for o in a.option_strings
            if o in ("--jobs", "--dask")}


def test_every_batch_command_has_one_jobs_and_dask_with_one_help_text():
    first = _options(BATCH[0])
    assert set(first) == {"--jobs", "--dask"}
    assert first["--jobs"][0] == 1 and first["--dask"][0] is None
    assert all(_options(c) == first for c in BATCH[1:])


@pytest.mark.parametrize("command, args", [("verify", []), ("sweep", ["s.json"]), ("replay", ["t.c3d", "--plant",
                                                                                   "p.fmu", "--controller", "pd"])])
def test_jobs_and_dask_parse_alike(command, args):
    parsed = parser().parse_args([command, *args, "--jobs", "3", "--dask", "local"])
    assert (parsed.jobs, parsed.dask) == (3, "local")
