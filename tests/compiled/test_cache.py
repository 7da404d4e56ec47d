"""The compiled cache is safe and self-healing.

- a library is loaded only with its checksum: a truncated or altered one is deleted, said once,
  and built again; one without its checksum is not loaded;
- a folder other users can write is not loaded from (a one-line warning, a private folder);
- two processes building the same artefact at once both succeed;
- ``nlpik cache`` lists the artefacts with their size and clears them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings

import casadi as ca
import numpy as np
import pytest

from nlpik.cli import main
from nlpik.compiled import cache
from nlpik.compiled.build import compile_functions


@pytest.fixture()
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("NLPIK_CACHE_DIR", str(tmp_path))
    cache.forget_warnings()
    yield tmp_path / "compiled"
    cache.forget_warnings()


def _square():
    x = ca.SX.sym("x", 3)
    return ca.Function("square", [x], [x * x + 1])


def _built_elsewhere(cache_dir, prefix: str, key: str) -> None:
    """Build the square's library in another process (a library this process has loaded must
    not be altered under it: its pages are mapped)."""
    code = (
        "import casadi as ca; from nlpik.compiled.build import compile_functions; "
        "x = ca.SX.sym('x', 3); f = ca.Function('square', [x], [x * x + 1]); "
        f"print(compile_functions({prefix!r}, {key!r}, [f])[1])"
    )
    env = {**os.environ, "NLPIK_CACHE_DIR": str(cache_dir.parent)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "True", out.stderr


def test_a_corrupt_library_is_rebuilt_and_said_once(cache_dir):
    key = cache.artefact_key("square")
    _built_elsewhere(cache_dir, "t", key)
    path = cache.library_path("t", key)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])  # truncated
    with pytest.warns(RuntimeWarning, match="corrupt .*checksum.*rebuilding"):
        assert cache.load("t", key, ["square"]) is None
    assert not path.exists()
    fns, compiled = compile_functions("t", key, [_square()])
    assert compiled
    np.testing.assert_allclose(np.asarray(fns[0]([1.0, 2.0, 3.0])).ravel(), [2.0, 5.0, 10.0])
    assert cache.entries()[0].checksum == "ok"


def test_a_solve_on_a_corrupt_library_warns_rebuilds_and_succeeds(cache_dir):
    """The fast path's own library, truncated in the cache: the solve says so once, builds it
    again and meets its goal with it."""
    from nlpik.figure.builtin import chain
    from nlpik.goals import PositionGoal
    from nlpik.problem.builder import build_problem
    from nlpik.solvers import solve

    code = textwrap.dedent(
        """
        from nlpik.figure.builtin import chain
        from nlpik.goals import PositionGoal
        from nlpik.problem.builder import build_problem
        from nlpik.solvers import solve
        pr = build_problem(chain(3, axes="zy"), [PositionGoal("tip", (0.4, 0.3, 0.1))])
        r = solve(pr, "fastpath", {"history": False, "compile": "wait"})
        print("compiled" in r.message)
        """
    )
    env = {**os.environ, "NLPIK_CACHE_DIR": str(cache_dir.parent)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "True", out.stderr
    (lib,) = cache_dir.glob("fastpath-*.so")
    lib.write_bytes(lib.read_bytes()[: lib.stat().st_size // 3])
    pr = build_problem(chain(3, axes="zy"), [PositionGoal("tip", (0.4, 0.3, 0.1))])
    with pytest.warns(RuntimeWarning, match="corrupt") as seen:
        res = solve(pr, "fastpath", {"history": False, "compile": "wait"})
    assert sum("corrupt" in str(w.message) for w in seen) == 1
    assert res.success and "compiled" in res.message
    assert cache.entries()[0].checksum == "ok"


def test_a_library_without_its_checksum_is_not_loaded(cache_dir):
    key = cache.artefact_key("square-2")
    _built_elsewhere(cache_dir, "t", key)
    path = cache.library_path("t", key)
    path.with_name(path.name + ".sha256").unlink()
    assert cache.entries()[0].checksum == "missing"
    with pytest.warns(RuntimeWarning, match="corrupt"):
        assert cache.load("t", key, ["square"]) is None


def test_a_folder_others_can_write_is_not_loaded_from(tmp_path, monkeypatch):
    shared = tmp_path / "shared"
    (shared / "compiled").mkdir(parents=True)
    os.chmod(shared / "compiled", 0o777)
    monkeypatch.setenv("NLPIK_CACHE_DIR", str(shared))
    cache.forget_warnings()
    with pytest.warns(UserWarning, match="other users can write it.*private folder"):
        folder = cache.cache_dir()
    assert folder != shared / "compiled" and (folder.stat().st_mode & 0o077) == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cache.cache_dir() == folder  # said once, the same private folder
    cache.forget_warnings()


def test_two_processes_building_the_same_artefact_both_succeed(cache_dir):
    code = textwrap.dedent(
        """
        import casadi as ca
        from nlpik.compiled import cache
        from nlpik.compiled.build import compile_functions
        x = ca.SX.sym("x", 40)
        f = ca.Function("f", [x], [ca.cumsum(ca.sin(x) * ca.cos(x)) ** 2])
        fns, ok = compile_functions("race", cache.artefact_key("race"), [f])
        assert ok and fns[0].class_name() == "External"
        print(float(fns[0]([0.1] * 40)[39]))
        """
    )
    env = {**os.environ, "NLPIK_CACHE_DIR": str(cache_dir.parent)}
    procs = [
        subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=120)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    assert outs[0] == outs[1]
    assert len(list(cache_dir.glob("race-*.so"))) == 1
    assert not list(cache_dir.glob(".*.part"))


def test_nlpik_cache_lists_sizes_and_clears(cache_dir, capsys):
    compile_functions("t", cache.artefact_key("cli"), [_square()])
    assert main(["cache", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["folder"] == str(cache_dir) and len(doc["artefacts"]) == 1
    art = doc["artefacts"][0]
    assert art["checksum"] == "ok" and art["bytes"] == doc["total_bytes"] > 0
    assert main(["cache"]) == 0
    assert art["name"] in capsys.readouterr().out
    assert main(["cache", "--clear"]) == 0
    assert "removed 2 files" in capsys.readouterr().out  # the library and its checksum
    assert not list(cache_dir.iterdir())
