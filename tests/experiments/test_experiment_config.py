"""Experiment configs: validation errors name the file and key path and the valid choices;
sweeps expand to the cartesian product; ``--set`` overrides by dotted path."""

from __future__ import annotations

import tomllib

import pytest
from experiment_helpers import chain3_config

from nlpik.errors import ConfigError
from nlpik.experiments.cases import expand
from nlpik.experiments.config import load_config
from nlpik.solvers import solver_names

SWEEP = """
[experiment]
name = "sweep"
repetitions = 2
time_limit = 3

[[figures]]
name = "chain"
params = { n = [3, 4] }

[[figures]]
name = "humanoid"

[[goal_sets]]
name = "tip"
figures = ["chain-3", "chain-4"]
goals = ["pose:tip", { kind = "position", site = "mid", weight = 0.5 }]
targets = 3

[[goal_sets]]
name = "hands"
figures = ["humanoid"]
goals = ["position:left_hand"]
targets = 2
generator = "beyond"

[starts]
kinds = ["rest", "random"]
seeds = [1, 2]

[[solvers]]
name = "ipopt"
settings = { max_iter = [5, 10], tol = [1e-6, 1e-8] }

[[solvers]]
name = "ipopt-lbfgs"
label = "lbfgs"
"""


def test_sweep_expands_to_the_cartesian_product(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    cfg = load_config(path)
    assert [f.label for f in cfg.figures] == ["chain-3", "chain-4", "humanoid"]
    labels = [s.label for s in cfg.solvers]
    assert labels == [
        "ipopt[max_iter=5,tol=1e-06]",
        "ipopt[max_iter=5,tol=1e-08]",
        "ipopt[max_iter=10,tol=1e-06]",
        "ipopt[max_iter=10,tol=1e-08]",
        "lbfgs",
    ]
    assert all(s.settings["time_limit"] == 3.0 for s in cfg.solvers)
    cases = expand(cfg)
    starts, solvers, reps = 3, 5, 2  # rest + two random seeds
    assert len(cases) == (2 * 3 + 1 * 2) * starts * solvers * reps
    ids = [c.case_id for c in cases]
    assert len(set(ids)) == len(ids)
    assert "chain-4/tip/t2/random2/ipopt[max_iter=10,tol=1e-08]/r1" in ids
    assert "humanoid/hands/t1/rest/lbfgs/r0" in ids
    assert not any(i.startswith("humanoid/tip/") for i in ids)  # goal set limited to the chains
    seeds = {c.target_seed for c in cases if c.problem.goal_set.name == "tip"}
    assert seeds == {0, 1, 2}  # seed (0) + target index


def test_expansion_is_stable_across_loads(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    a = [c.keys() for c in expand(load_config(path))]
    b = [c.keys() for c in expand(load_config(path))]
    assert a == b


def _error(tmp_path, text: str, overrides=()) -> str:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(path, overrides)
    msg = str(info.value)
    assert msg.startswith(str(path)), msg
    return msg


BASE = chain3_config


@pytest.mark.parametrize(
    "old, new, expected",
    [
        (
            'name = "chain3"',
            'name = "chain3"\nrepetitons = 2',
            ["experiment.repetitons: unknown key", "did you mean 'repetitions'"],
        ),
        (
            "time_limit = 5.0",
            'time_limit = "fast"',
            ["experiment.time_limit: must be a number", "'fast'"],
        ),
        ("time_limit = 5.0", "time_limit = -1", ["experiment.time_limit: must be > 0"]),
        (
            'name = "chain-3"',
            'name = "chain-x"',
            ["figures[0].name: unknown built-in figure", "'chain'", "'humanoid'"],
        ),
        (
            'goals = ["pose:tip"]',
            'goals = ["pose:hand"]',
            ["goal_sets[0].goals[0]", "no site 'hand'", "'tip'", "'mid'"],
        ),
        (
            'goals = ["pose:tip"]',
            'goals = ["teleport:tip"]',
            ["goal_sets[0].goals[0]", "unknown goal kind 'teleport'", "'pose'"],
        ),
        (
            'goals = ["pose:tip"]',
            'goals = [{ kind = "pose", site = "tip", wieght = 2 }]',
            ["goal_sets[0].goals[0].wieght: unknown key", "'weight'"],
        ),
        (
            "seed = 11",
            'seed = 11\nfigures = ["arm"]',
            ["goal_sets[0].figures[0]", "unknown figure 'arm'", "'chain-3'"],
        ),
        ("seed = 11", "seed = 11\nhard = [1]", ["goal_sets[0].hard[0]", "goal index 0..0"]),
        (
            "seed = 11",
            'seed = 11\ngenerator = "nearby"',
            ["goal_sets[0].generator", "'reachable'", "'conflict'", "'file'"],
        ),
        (
            "seed = 11",
            'seed = 11\nlinear = [{ coeffs = { "j0" = 1, "knee" = -1 }, eq = 0 }]',
            ["goal_sets[0].linear[0].coeffs.knee", "no coordinate 'knee'", "'j0', 'j1', 'j2'"],
        ),
        (
            "seed = 11",
            "seed = 11\ntolerances = { position = 0 }",
            ["goal_sets[0].tolerances.position: must be > 0"],
        ),
        (
            'name = "ipopt"',
            'name = "snopt"',
            ["solvers[0].name: unknown solver 'snopt'", "'ipopt'", "'ipopt-lbfgs'"],
        ),
        (
            "max_iter = [3, 100]",
            "max_itr = 3",
            ["solvers[0].settings.max_itr: unknown setting", "'max_iter'"],
        ),
        (
            "max_iter = [3, 100]",
            'max_iter = "many"',
            ["solvers[0].settings.max_iter: must be integer", "'many'"],
        ),
        (
            "max_iter = [3, 100]",
            "max_iter = [3, 2.5]",
            ["solvers[0].settings.max_iter[1]: must be integer", "2.5"],
        ),
        (
            'max_iter = [3, 100] }\n\n[[solvers]]\nname = "ipopt-lbfgs"',
            'max_iter = 100 }\n\n[[solvers]]\nname = "ipopt"',
            ["solvers[1]: solver label 'ipopt' is used twice", "distinct label"],
        ),
    ],
)
def test_errors_name_the_key_path_and_the_valid_choices(tmp_path, old, new, expected):
    text = BASE(tmp_path).read_text()
    assert old in text
    msg = _error(tmp_path, text.replace(old, new, 1))
    for piece in expected:
        assert piece in msg, msg


def test_more_errors(tmp_path):
    text = BASE(tmp_path).read_text()
    assert "unknown key" in _error(tmp_path, text + "\n[reports]\nx = 1\n")
    msg = _error(tmp_path, text + '\n[starts]\nkinds = ["rest", "lucky"]\n')
    assert "starts.kinds[1]: unknown start kind 'lucky'" in msg and "'random'" in msg
    path = tmp_path / "no_solvers.toml"
    path.write_text(text.split("[[solvers]]")[0])
    # no [[solvers]]: the default back end
    assert [s.name for s in load_config(path).solvers] == ["auto"]
    msg = _error(tmp_path, "solvers = []\n" + text.split("[[solvers]]")[0])
    assert "give at least one [[solvers]] table" in msg
    assert "not valid TOML" in _error(tmp_path, text + "\n[[figures]\n")
    msg = _error(tmp_path, text + '\n[starts]\nkinds = ["given"]\nq = [0, 0]\n')
    assert "starts.q: must have 3 numbers" in msg


def test_overrides_by_dotted_path(tmp_path):
    path = BASE(tmp_path)
    base = load_config(path)
    cfg = load_config(
        path,
        [
            "experiment.time_limit=2",
            "goal_sets.0.targets=5",
            "solvers.1.settings.max_iter=50",
            "solvers[0].settings.tol=1e-6",
            "experiment.name=renamed",
        ],
    )
    assert cfg.experiment.time_limit == 2.0 and cfg.experiment.name == "renamed"
    assert cfg.goal_sets[0].targets == 5
    # the experiment's cap
    assert (
        cfg.solvers[2].settings["max_iter"] == 50 and base.solvers[2].settings["max_iter"] == 1000
    )
    assert {s.settings["tol"] for s in cfg.solvers[:2]} == {1e-6}
    assert len(expand(cfg)) == 5 * 3 and len(expand(base)) == 3 * 3
    assert cfg.overrides[0] == "experiment.time_limit=2"


def test_override_errors(tmp_path):
    path = BASE(tmp_path)
    with pytest.raises(
        ConfigError, match=r"index 5 is out of range; solvers has 2 entries \(valid indices 0..1\)"
    ):
        load_config(path, ["solvers.5.settings.max_iter=1"])
    with pytest.raises(ConfigError, match=r"solvers\[1\].settings.max_iter: must be integer"):
        load_config(path, ["solvers.1.settings.max_iter=lots"])
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        load_config(path, ["experiment.time_limit"])


def test_targets_from_a_file(tmp_path):
    (tmp_path / "targets.toml").write_text("""
[[target]]
[[target.goal]]
kind = "position"
site = "tip"
target = [0.5, 0.2, 0.1]

[[target]]
[[target.goal]]
kind = "position"
site = "tip"
target = [0.1, 0.6, 0.0]
""")
    text = (
        BASE(tmp_path)
        .read_text()
        .replace('goals = ["pose:tip"]\ntargets = 3', 'generator = "file"\nfile = "targets.toml"')
    )
    path = tmp_path / "file.toml"
    path.write_text(text)
    cfg = load_config(path)
    assert cfg.goal_sets[0].targets == 2
    cases = expand(cfg)
    assert len(cases) == 2 * 3 and {c.target_seed for c in cases} == {-1}
    (tmp_path / "targets.toml").write_text(
        (tmp_path / "targets.toml")
        .read_text()
        .replace('site = "tip"\ntarget = [0.1', 'site = "mid"\ntarget = [0.1', 1)
    )
    with pytest.raises(ConfigError, match="same goals"):
        load_config(path)


def test_bundled_quickstart_names_auto_with_and_without_restarts_and_four_others():
    from nlpik.cli.run import bundled_config

    path = bundled_config("quickstart")
    data = tomllib.loads(path.read_text())
    names = [s["name"] for s in data["solvers"]]
    assert names == ["auto", "auto", "ipopt", "nlopt-slsqp", "zhao-badler", "dls"]
    assert data["solvers"][1]["settings"] == {"restarts": False}
    missing = [n for n in names if n not in solver_names()]
    if missing:  # back ends still being written: the error must say which one
        with pytest.raises(ConfigError, match=f"unknown solver '{missing[0]}'"):
            load_config(path)
    else:
        cfg = load_config(path)
        assert {f.label for f in cfg.figures} == {"chain-7", "humanoid"}
        assert len(expand(cfg)) == (8 + 8) * 6
