"""A misspelt name gets the closest valid one, and a long list of valid names is cut to the closest
ones instead of the first twenty."""

from __future__ import annotations

import pytest

from nlpik.errors import ConfigError, FigureError, closest
from nlpik.experiments import load_config
from nlpik.figure import builtin_figure

BASE = """
[experiment]
name = "dym"
executor = "{executor}"
[[figures]]
name = "octopus-16x3"
[[goal_sets]]
name = "tips"
goals = ["{goal}"]
[starts]
kinds = ["{start}"]
[[solvers]]
name = "{solver}"
settings = {settings}
"""


def _error(tmp_path, **kw) -> str:
    fields = {
        "executor": "serial",
        "goal": "position:arm15_tip",
        "start": "rest",
        "solver": "sqpmethod",
        "settings": "{}",
        **kw,
    }
    path = tmp_path / "dym.toml"
    path.write_text(BASE.format(**fields))
    with pytest.raises(ConfigError) as info:
        load_config(path)
    return str(info.value)


def test_a_missing_site_of_a_figure_with_many_sites_offers_the_closest(tmp_path):
    sites = list(builtin_figure("octopus-16x3").site_index)
    assert len(sites) == 33
    msg = _error(tmp_path, goal="position:arm15_tpi")
    assert (
        "goal_sets[0].goals[0]: figure 'octopus-16x3' has no site 'arm15_tpi' (did you mean "
        "'arm15_tip'?)" in msg
    )
    assert "(33 in all; these are the closest)" in msg
    listed = msg.split("valid sites: ")[1]
    # the closest first, not the first twenty in figure order
    assert listed.startswith("'arm15_tip'")
    with pytest.raises(FigureError, match="did you mean 'arm15_tip'"):
        builtin_figure("octopus-16x3").site("arm15_tpi")


@pytest.mark.parametrize(
    ("kw", "where", "hint"),
    [
        ({"solver": "sqpmetod"}, "solvers[0].name", "did you mean 'sqpmethod'?"),
        ({"settings": '{ qpsol = "qrpq" }'}, "solvers[0].settings.qpsol", "did you mean 'qrqp'?"),
        (
            {"settings": '{ hesian = "exact" }'},
            "solvers[0].settings.hesian",
            "did you mean 'hessian'?",
        ),
        ({"executor": "proces"}, "experiment.executor", "did you mean 'process'?"),
        ({"start": "randon"}, "starts.kinds[0]", "did you mean 'random'?"),
        ({"goal": "positon:arm0_tip"}, "goal_sets[0].goals[0]", "did you mean 'position'?"),
    ],
)
def test_misspelt_names_and_values_in_a_config_get_the_closest(tmp_path, kw, where, hint):
    msg = _error(tmp_path, **kw)
    assert f": {where}: " in msg and hint in msg, msg


def test_closest_lists_every_name_of_a_short_list_in_order():
    assert closest("x", ["b", "a", "c"]) == "'b', 'a', 'c'"
