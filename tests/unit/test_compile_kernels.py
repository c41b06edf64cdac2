"""A fresh clone's first run says it is compiling the numba kernels instead of sitting silent."""
from __future__ import annotations

from racecar.stack import compile_kernels


def test_an_empty_cache_is_seen_and_the_first_run_says_so(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # where numba would look: nothing compiled there
    assert not compile_kernels.cached()
    compiled = []
    monkeypatch.setattr(compile_kernels, "compile_all", lambda: compiled.append(True))
    compile_kernels.ensure_compiled("racecar")
    assert compiled == [True]
    assert "racecar: first run: compiling the numba kernels" in capsys.readouterr().err


def test_once_compiled_the_cache_is_seen_and_nothing_is_said(monkeypatch, capsys):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    compile_kernels.ensure_compiled("racecar")  # compiles on a fresh clone, as the first run would
    assert compile_kernels.cached()
    capsys.readouterr()
    compile_kernels.ensure_compiled("racecar")
    assert capsys.readouterr().err == ""
