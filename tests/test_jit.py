"""The compiled step's cache is keyed by every compiled module's source."""

import os
import re
import subprocess
import sys
from pathlib import Path

import ntrailer
from ntrailer import _jit

SRC = Path(ntrailer.__file__).resolve().parent


def test_every_module_that_compiles_is_in_the_cache_key():
    uses = {
        p.relative_to(SRC).with_suffix("").as_posix().replace("/", ".")
        for p in SRC.rglob("*.py")
        if re.search(r"^from \.+_jit import|^from \.+ import _jit", p.read_text(), re.M)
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


def test_inlined_twins_compute_the_same_bits_and_inline_their_callees():
    """The lanes' twins: the same code, callees rebound to twins, their own cache names."""
    import numba
    import numpy as np

    from ntrailer import _trig
    from ntrailer.control import law as control
    from ntrailer.model import limits

    law = _jit.inlined(control.law)
    assert law is _jit.inlined(control.law)  # one twin per function
    names = law.py_func.__globals__
    assert names["sincos"] is _jit.inlined(_trig.sincos)
    assert names["atan2"] is _jit.inlined(_trig.atan2)
    assert names["wrap_angle"] is _jit.inlined(control.wrap_angle)
    assert control.law.py_func.__globals__["sincos"] is _trig.sincos  # the original: untouched
    assert law.targetoptions.get("inline") == "always"
    assert control.law.targetoptions.get("inline", "never") == "never"
    assert law.py_func.__qualname__ != control.law.py_func.__qualname__

    @numba.njit
    def both(xs):  # the twin inlined into a loop, the original called
        out = np.empty((xs.shape[0], 4))
        for i in range(xs.shape[0]):
            x, y, th = xs[i]
            out[i, 0], out[i, 1] = law(0, x, y, th, 3.0, 2.0)
            out[i, 2], out[i, 3] = control.law(0, x, y, th, 3.0, 2.0)
        return out

    xs = np.random.default_rng(0).uniform(-4.0, 4.0, (500, 3))
    xs[:5] = [[0, 0, 0], [1e-300, 0, 0], [0, -2, 3.1], [-1, 1e-9, -3.14], [2, 2, np.pi]]
    out = both(xs)
    np.testing.assert_array_equal(out[:, :2], out[:, 2:])
    lim = _jit.inlined(limits.limit)
    for w, u in [(3.0, -2.0), (0.1, 0.05), (-9.0, 9.0)]:
        args = (w, u, 0.2, -0.1, 2.0, 1.0, 5.0, 2.0, True, 0.01)
        assert lim(*args) == limits.limit(*args)


def test_a_variant_refuses_a_constant_its_function_does_not_read():
    import pytest

    from ntrailer.control import law as control

    with pytest.raises(ValueError, match="does not read a global 'NOT_THERE'"):
        _jit.variant(control.law, "x", NOT_THERE=1)


def test_use_python_leaves_out_a_compiled_module_whose_extra_is_missing():
    """The first run without the gym extra: the vector env's compiled module cannot be
    imported (ntrailer.envs needs gymnasium), and the uncompiled run goes on without it."""
    code = (
        "import sys; sys.modules['gymnasium'] = None\n"  # as if not installed
        "from ntrailer import _jit\n"
        "assert _jit.use_python() > 0\n"
        "import ntrailer as nt\n"
        "r = nt.simulate(duration=0.05)\n"
        "assert 'ntrailer.envs._gym' not in sys.modules and r.state.shape[0] == 51\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC.parent)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
