"""atomic_write, the one write-then-rename of every FMU and SSP writer: a failure while
writing keeps the user's file and leaves no temporary; a success has the user's umask."""

from __future__ import annotations

import os
import zipfile

import pytest

from armrobot.controllers.torques import Passive
from armrobot.errors import atomic_write
from armrobot.fmu.controllers import build_controller_fmu

USERS = b"the user's own file"


def test_a_failure_while_writing_keeps_the_existing_file_and_leaves_no_temporary(tmp_path):
    out = tmp_path / "model.fmu"
    out.write_bytes(USERS)
    with pytest.raises(OSError, match="disk full"):
        with atomic_write(out) as partial:
            partial.write_bytes(b"half an FMU")
            raise OSError("disk full")
    assert out.read_bytes() == USERS
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.fmu"]


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640)])
def test_a_complete_write_replaces_the_file_with_the_users_umask(umask, mode, tmp_path):
    out = tmp_path / "new" / "system.ssp"  # its folder is created
    old = os.umask(umask)
    try:
        with atomic_write(out) as partial:
            assert partial.parent == out.parent and partial != out and not out.exists()
            partial.write_bytes(b"complete")
    finally:
        os.umask(old)
    assert out.read_bytes() == b"complete"
    assert out.stat().st_mode & 0o777 == mode
    assert [p.name for p in out.parent.iterdir()] == ["system.ssp"]


def test_a_controller_fmu_that_fails_half_written_keeps_the_users_fmu(tmp_path, monkeypatch):
    import zipfile

    out = tmp_path / "passive.fmu"
    out.write_bytes(USERS)
    sizes, written = [], []
    writestr = zipfile.ZipFile.writestr

    def failing(self, info, data, *args, **kwargs):  # the disk fills after a few members (the binary among them)
        written.append(info)
        if len(written) == 4:
            self.fp.flush()
            sizes.extend(p.stat().st_size for p in tmp_path.glob(".passive.fmu.*"))
            raise OSError("disk full")
        return writestr(self, info, data, *args, **kwargs)

    monkeypatch.setattr(zipfile.ZipFile, "writestr", failing)
    with pytest.raises(OSError, match="disk full"):
        build_controller_fmu(Passive(), out, fmi=3, force=True, platforms="host")
    assert len(sizes) == 1 and sizes[0] > 1000  # a temporary beside the FMU, half written
    assert out.read_bytes() == USERS
    assert sorted(p.name for p in tmp_path.iterdir()) == ["passive.fmu"]


def test_a_trial_writer_failing_half_way_keeps_the_file_and_lists_no_temporary(tmp_path):
    from armrobot.data.files import trial_files
    from armrobot.errors import write_file  # what the trial writers write through
    from armrobot.errors import OutputError  # the one write error of every writer

    target = tmp_path / "reach.c3d"
    target.write_bytes(b"the user's trial")

    def half_way(temporary):
        temporary.write_bytes(b"half a trial")
        assert temporary.suffix == ".c3d" and temporary.name.startswith(".")
        assert trial_files([tmp_path]) == [target]  # a temporary is never taken for a trial
        raise OSError(28, "No space left on device")

    with pytest.raises(OutputError, match="reach.c3d: cannot write: No space left on device"):
        write_file(target, half_way, force=True, suffix=".c3d")
    assert target.read_bytes() == b"the user's trial" and sorted(tmp_path.iterdir()) == [target]
