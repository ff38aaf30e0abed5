"""The compiled step's cache is keyed by every compiled module's source."""

import re
from pathlib import Path

import ntrailer
from ntrailer import _jit

SRC = Path(ntrailer.__file__).resolve().parent


def test_every_module_that_compiles_is_in_the_cache_key():
    uses = {
        p.stem
        for p in SRC.glob("*.py")
        if re.search(r"^from \._jit import|^from \. import _jit", p.read_text(), re.M)
    }
    assert uses | {"_jit"} == set(_jit.COMPILED)


def test_cache_folder_depends_on_the_sources(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    first = _jit._cache_dir()
    assert first.startswith(str(tmp_path / "ntrailer"))
    original = Path.read_bytes

    def edited(self):
        data = original(self)
        return data + b"# edited" if self.name == "controller.py" else data

    monkeypatch.setattr(Path, "read_bytes", edited)
    assert _jit._cache_dir() != first
