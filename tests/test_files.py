"""ntrailer.io.files: outputs appear whole or not at all."""

import os
import stat

import pytest

from ntrailer.errors import InputError
from ntrailer.io.files import atomic_path, atomic_write


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


def test_writes_text_as_utf8_and_binary(tmp_path):
    atomic_write(tmp_path / "a.md", lambda f: f.write("θ – β\n"))
    assert (tmp_path / "a.md").read_bytes() == "θ – β\n".encode()
    atomic_write(tmp_path / "b.bin", lambda f: f.write(b"\x00\xff"), mode="wb")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\xff"
    assert _listing(tmp_path) == ["a.md", "b.bin"]


def test_a_failing_writer_leaves_no_file_and_keeps_the_old_one(tmp_path):
    def half(f):
        f.write("half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(tmp_path / "new.json", half)
    assert _listing(tmp_path) == []
    old = tmp_path / "old.json"
    old.write_text("old")
    with pytest.raises(RuntimeError):
        atomic_write(old, half)
    assert old.read_text() == "old" and _listing(tmp_path) == ["old.json"]
    atomic_write(old, lambda f: f.write("new"))
    assert old.read_text() == "new" and _listing(tmp_path) == ["old.json"]


def test_missing_folder_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="folder .*no.* does not exist"):
        atomic_write(tmp_path / "no" / "x.json", lambda f: f.write("x"))
    with pytest.raises(InputError, match="does not exist"):
        with atomic_path(tmp_path / "no" / "x.gif"):
            pass  # pragma: no cover
    assert _listing(tmp_path) == []


def test_permissions_follow_the_umask_like_open(tmp_path):
    previous = os.umask(0o027)
    try:
        atomic_write(tmp_path / "r.json", lambda f: f.write("{}"))
        with open(tmp_path / "plain.json", "w") as f:
            f.write("{}")
    finally:
        os.umask(previous)
    mode = stat.S_IMODE((tmp_path / "r.json").stat().st_mode)
    assert mode == stat.S_IMODE((tmp_path / "plain.json").stat().st_mode) == 0o640
    assert os.umask(previous) == previous  # the umask was restored, not left changed
    os.umask(previous)


def test_atomic_path_renames_only_on_success(tmp_path):
    target = tmp_path / "run.gif"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".run.gif.")
        assert tmp.exists() and not target.exists()
        tmp.write_bytes(b"GIF89a")
    assert target.read_bytes() == b"GIF89a" and _listing(tmp_path) == ["run.gif"]
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(tmp_path / "other.gif") as tmp:
            tmp.write_bytes(b"partial")
            raise KeyboardInterrupt
    assert _listing(tmp_path) == ["run.gif"]


def test_bad_mode_is_refused(tmp_path):
    with pytest.raises(ValueError, match="mode = 'a'"):
        atomic_write(tmp_path / "x", lambda f: None, mode="a")
    assert _listing(tmp_path) == []


def test_result_module_still_re_exports_atomic_write():
    from ntrailer.io import files, result

    assert result.atomic_write is files.atomic_write
    assert "atomic_write" in result.__all__
