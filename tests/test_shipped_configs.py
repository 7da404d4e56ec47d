"""Every config the repository ships loads: each experiment config under experiments/ and
configs/ passes ``nlpik run CONFIG --dry-run``, each motion config loads as ``nlpik animate``
reads it, and every other .toml there is a target file some experiment config names. A change
to validation that refuses a shipped config (as a back end's refused setting once did) fails
here, not at the study's next run."""

from __future__ import annotations

import importlib.util
import tomllib
from pathlib import Path

import pytest

from nlpik.cli import main
from nlpik.motion.config import load_motion_config

ROOT = Path(__file__).resolve().parents[1]
TOMLS = sorted(p for d in ("experiments", "configs") for p in (ROOT / d).rglob("*.toml"))


def _kind(path: Path) -> str:
    data = tomllib.loads(path.read_text())
    return "experiment" if "experiment" in data else "motion" if "motion" in data else "other"


EXPERIMENTS = [p for p in TOMLS if _kind(p) == "experiment"]
MOTIONS = [p for p in TOMLS if _kind(p) == "motion"]


def _rel(p: Path) -> str:
    return str(p.relative_to(ROOT))


def _overrides(config: Path) -> list[str]:
    """The ``--set`` a study's run.py gives its config (experiments/fair: the URDFs' paths)."""
    run = config.parent / "run.py"
    if not run.exists() or "def overrides" not in run.read_text():
        return []
    spec = importlib.util.spec_from_file_location(f"_study_{config.parent.name}", run)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    try:
        return module.overrides()
    except SystemExit as exc:  # its one line when a test dependency is missing
        pytest.skip(str(exc))


def test_the_shipped_configs_are_found():
    names = {_rel(p) for p in EXPERIMENTS}
    assert {"configs/quickstart.toml", "experiments/arm_protocol/config.toml"} <= names
    assert {"experiments/scaling/config.toml", "experiments/fair/config.toml"} <= names
    assert len(MOTIONS) >= 3


@pytest.mark.parametrize("config", EXPERIMENTS, ids=_rel)
def test_every_experiment_config_passes_a_dry_run(config, tmp_path, capsys):
    argv = ["run", str(config), "--dry-run", "--out", str(tmp_path / "out")]
    for s in _overrides(config):
        argv += ["--set", s]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 0, err
    assert not (tmp_path / "out").exists()  # a dry run writes nothing


@pytest.mark.parametrize("config", MOTIONS, ids=_rel)
def test_every_motion_config_loads(config):
    assert load_motion_config(config).name


def test_every_other_toml_is_a_target_file_a_shipped_config_names():
    named = set()
    for config in EXPERIMENTS:
        for g in tomllib.loads(config.read_text()).get("goal_sets", []):
            if "file" in g:
                named.add((config.parent / g["file"]).resolve())
    others = [p for p in TOMLS if _kind(p) == "other"]
    assert others, "the constraints study's target files"
    assert [_rel(p) for p in others if p.resolve() not in named] == []


def test_a_config_goal_on_a_urdf_link_left_out_gives_the_figure_s_one_message(tmp_path, capsys):
    from nlpik.figure.builtin import builtin_figure

    config = tmp_path / "c.toml"
    config.write_text(
        '[experiment]\nname = "c"\n[[figures]]\nname = "panda"\n'
        '[[goal_sets]]\nname = "g"\ngoals = ["position:panda_link4"]\n'
        '[[solvers]]\nname = "dls"\n'
    )
    assert main(["run", str(config), "--dry-run"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    # the message every other place that looks a site up gives, with the config's own hint
    assert builtin_figure("panda").no_site("panda_link4") in line, line
    assert "all_links = true" in line and "figures = [...]" in line
    config.write_text(config.read_text().replace("panda_link4", "panda_hnd_tcp"))
    assert main(["run", str(config), "--dry-run"]) == 2
    line = capsys.readouterr().err
    assert "did you mean 'panda_hand_tcp'" in line and "all_links" not in line
