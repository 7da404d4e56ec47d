"""``reports/auto_targets/README.md`` is its data: its headline numbers are recomputed here from
the CSV files beside it with pandas (not with the study's report code)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

OUT = Path(__file__).resolve().parents[1] / "reports" / "auto_targets"
pytestmark = pytest.mark.skipif(not (OUT / "README.md").exists(), reason="not yet run")


@pytest.fixture(scope="module")
def text():
    return (OUT / "README.md").read_text()


def test_the_provenance_is_stated(text):
    meta = json.loads((OUT / "machine.json").read_text())
    assert f"Produced by `{meta['command']}` at commit `{meta['git_commit'][:12]}`" in text
    for name, sec in meta["sections"].items():
        assert f"{name} {sec['load_before']:.1f}→{sec['load_after']:.1f}" in text


def test_cold_starts_and_the_cli_pairs(text):
    c = pd.read_csv(OUT / "cold.csv")
    hum, ch = c[c.kind == "humanoid"], c[c.kind == "chain-1000"]
    assert f"median {hum['first'].median():.3f} s over {len(hum)} fresh processes" in text
    assert f"median {hum['second'].median() * 1e3:.0f} ms" in text
    assert f"median {ch['first'].median():.2f} s over {len(ch)} fresh processes" in text
    cli = pd.read_csv(OUT / "cli.csv")
    cold = cli[cli.cache == "cold"].wall.median()
    warm = cli[cli.cache == "warm"].wall.median()
    assert f"{cold:.2f} s against {warm:.2f} s: {cold / warm:.2f}×" in text


def test_the_race_and_the_near_tolerance_case(text):
    race = pd.read_csv(OUT / "race.csv")
    for name in ("panda", "panda-1e-5", "humanoid", "chain-100"):
        g = race[(race.model == name) & (race.route == "compiled")]
        assert f"{int(g.success.sum())}/{len(g)} ({g.success.mean():.1%}), median " in text
        assert f"median {g.wall.median() * 1e3:.3f} ms (back end" in text
    near = pd.read_csv(OUT / "near_tolerance.csv")
    assert f"median {near.solve_time.median() * 1e3:.3f} ms" in text


def test_the_unreachable_table(text):
    u, reach = pd.read_csv(OUT / "unreachable.csv"), pd.read_csv(OUT / "reachable.csv")
    least = u.groupby(["figure", "goal_set", "target", "start"])["objective"].min()
    auto = u[u.solver == "auto"].set_index(["figure", "goal_set", "target", "start"])
    rel = (auto.objective - least.loc[auto.index]) / least.loc[auto.index].abs()
    for (fig, gs), g in auto.groupby(level=[0, 1], sort=False):
        r = reach[(reach.figure == fig) & (reach.goal_set == gs)].solve_time.median()
        med = g.solve_time.median()
        within = (rel.loc[(fig, gs)] <= 1e-6).mean()
        assert (
            f"| {fig} / {gs} | {len(g)} | {med * 1e3:.2f} | {r * 1e3:.3f} | {med / r:.0f} "
            f"| {within:.0%} |" in text
        )
