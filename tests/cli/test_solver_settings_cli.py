"""Settings are discoverable: ``nlpik solvers NAME`` lists every setting of a back end with its
default and meaning; misspelt names and values get the closest valid one."""

from __future__ import annotations

import json

import pytest

from nlpik.cli import main
from nlpik.errors import SolverError
from nlpik.solvers import COMMON_SETTINGS, get_solver, resolve_settings, solver_names
from nlpik.solvers.base import setting_rows


@pytest.mark.parametrize("name", solver_names())
def test_every_setting_of_every_back_end_has_a_meaning(name):
    cls = get_solver(name)
    rows = {r["key"]: r for r in setting_rows(cls)}
    assert set(rows) == (set(COMMON_SETTINGS) | set(cls.settings)) - set(cls.ignores)
    missing = [k for k, r in rows.items() if not r["meaning"].strip()]
    assert not missing, f"{name}: settings without a meaning (add them to setting_help): {missing}"
    for k, r in rows.items():  # the defaults shown are the ones solve() resolves
        assert r["default"] == resolve_settings(cls, None)[k]


def test_solvers_name_prints_each_setting_with_default_and_meaning(capsys):
    assert main(["solvers", "zhao-badler", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = {r["key"]: r for r in doc["settings"]}
    assert (
        rows["max_iter"]["default"] == 1000 and rows["max_iter"]["origin"] == "common, own default"
    )
    assert rows["armijo"]["default"] == 1e-4 and "sufficient-decrease" in rows["armijo"]["meaning"]
    # its own default for the common tol: no objective threshold, it stops on the tolerances
    assert rows["tol"]["origin"] == "common, own default" and rows["tol"]["default"] == 0.0
    assert rows["time_limit"]["origin"] == "common"
    assert main(["solvers", "restarts"]) == 0
    text = capsys.readouterr().out
    assert (
        "inner_settings" in text and "'budget' is accepted as an old name for 'time_limit'" in text
    )


def test_a_misspelt_solver_name_gets_the_closest(capsys):
    assert main(["solvers", "zhao-badlr"]) == 2
    assert "did you mean 'zhao-badler'?" in capsys.readouterr().err


def test_misspelt_setting_names_and_values_get_the_closest():
    with pytest.raises(
        SolverError, match="unknown setting 'dampng' \\(did you mean 'damping'\\?\\)"
    ):
        resolve_settings(get_solver("dls"), {"dampng": 0.1})
    with pytest.raises(
        SolverError, match="unknown hessian 'gauss-newtn' \\(did you mean 'gauss-newton'\\?\\)"
    ):
        resolve_settings(get_solver("sqpmethod"), {"hessian": "gauss-newtn"})


def test_restarts_has_one_time_setting():
    cls = get_solver("restarts")
    assert "budget" not in resolve_settings(cls, None)
    assert resolve_settings(cls, {"budget": 0.5})["time_limit"] == 0.5  # the old name maps onto it
    with pytest.raises(SolverError, match="'budget' is another name for 'time_limit'"):
        resolve_settings(cls, {"budget": 0.5, "time_limit": 2.0})
