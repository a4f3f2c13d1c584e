"""Atomic outputs get the permissions of any file or folder the user's umask gives."""

import os
import stat

import pytest

from pcrl.atomic import atomic_dir, atomic_path


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_outputs_follow_the_umask_not_the_temporary_files_0600(tmp_path, umask):
    old = os.umask(umask)
    try:
        with atomic_dir(tmp_path / "folder") as staging:
            (staging / "inside.txt").write_text("x")
        with atomic_path(tmp_path / "file.txt") as tmp:
            tmp.write_text("x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "folder").stat().st_mode) == 0o777 & ~umask
    assert stat.S_IMODE((tmp_path / "file.txt").stat().st_mode) == 0o666 & ~umask
