"""The fast path in experiment configs: the runner fills every back end's common settings
(time_evals among them) with the experiment's defaults, which must not count as asking the fast
path for a setting it refuses; its ``compile`` takes a name beside true and false."""

from __future__ import annotations

from pathlib import Path

import pytest
from experiment_helpers import chain3_config

from nlpik.errors import ConfigError, SolverError
from nlpik.experiments.config import load_config
from nlpik.solvers import get_solver
from nlpik.solvers.base import resolve_settings

ROOT = Path(__file__).resolve().parents[2]


def fastpath(settings: str = "") -> str:
    return f'\n[[solvers]]\nname = "fastpath"\n{settings}\n'


def test_fastpath_is_taken_by_a_config_with_the_experiment_defaults(tmp_path):
    cfg = load_config(chain3_config(tmp_path, solvers=fastpath()))
    ((solver, settings),) = [(s.name, s.settings) for s in cfg.solvers]
    assert solver == "fastpath" and settings["time_evals"] is False


def test_asking_the_fastpath_to_time_evaluations_is_still_refused(tmp_path):
    path = chain3_config(tmp_path, solvers=fastpath(), experiment="time_evals = true")
    with pytest.raises(ConfigError, match="does not take 'time_evals'"):
        load_config(path)
    with pytest.raises(SolverError, match="does not take 'time_evals'"):
        resolve_settings(get_solver("fastpath"), {"time_evals": True})


@pytest.mark.parametrize("value", ['"always"', '"wait"', "false", "true"])
def test_compile_takes_its_names_and_booleans(tmp_path, value):
    path = chain3_config(tmp_path, solvers=fastpath(f"settings = {{ compile = {value} }}"))
    (spec,) = load_config(path).solvers
    assert spec.settings["compile"] == {"true": True, "false": False}.get(value, value.strip('"'))


@pytest.mark.parametrize("value", ['"sometimes"', "1.5"])
def test_compile_refuses_anything_else_naming_the_valid_values(tmp_path, value):
    path = chain3_config(tmp_path, solvers=fastpath(f"settings = {{ compile = {value} }}"))
    with pytest.raises(ConfigError, match="compile") as e:
        load_config(path)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("study", ["arm_protocol", "scaling", "whole_body"])
def test_the_shipped_studies_with_the_fast_path_load(study):
    cfg = load_config(ROOT / "experiments" / study / "config.toml")
    assert any(s.name == "fastpath" for s in cfg.solvers)
