"""Every back end against the whole-body kinds (centre of mass, support, collision, relative),
soft and hard, on a small MJCF model with masses and capsules: ``--dry-run`` refuses exactly the
pairs written out below (hard goals for the back ends that take none, the position-only baselines
for every new kind, equality rows for the inequality-only NLopt methods), and every other pair
runs — no back end claims a kind and then fails on it."""

from __future__ import annotations

import pandas as pd
import pytest

from nlpik.cli import main
from nlpik.experiments import load_config, run_experiment
from nlpik.experiments.refusals import find_refusals
from nlpik.solvers import solver_names

ARM = """<mujoco model="stand-arms">
  <worldbody>
    <body name="base">
      <geom name="post" type="capsule" fromto="0 0 0.05 0 0 0.6" size="0.05" mass="4"/>
      <site name="foot_a" pos="0.2 0 0"/>
      <site name="foot_b" pos="-0.1 0.17 0"/>
      <site name="foot_c" pos="-0.1 -0.17 0"/>
      {arms}
    </body>
  </worldbody>
</mujoco>
"""
ONE_ARM = """
      <body name="upper{s}" pos="0 {y} 0.6">
        <joint name="yaw{s}" axis="0 0 1" range="-170 170"/>
        <joint name="shoulder{s}" axis="0 1 0" range="-120 120"/>
        <geom name="upper{s}" type="capsule" fromto="0 0 0 0.3 0 0" size="0.04" mass="1"/>
        <body name="fore{s}" pos="0.3 0 0">
          <joint name="elbow{s}" axis="0 1 0" range="-150 150"/>
          <geom name="fore{s}" type="capsule" fromto="0 0 0 0.3 0 0" size="0.035" mass="0.8"/>
          <site name="tip{s}" pos="0.3 0 0"/>
        </body>
      </body>"""
#: Two 3-DoF arms on a post standing on three feet, with masses and capsules.
MODEL = ARM.format(arms=ONE_ARM.format(s="", y=0.1) + ONE_ARM.format(s="_l", y=-0.1))
KINDS = {
    "com": '{ kind = "com", horizontal = true }',
    "support": '{ kind = "support", sites = ["foot_a", "foot_b", "foot_c"], margin = 0.02 }',
    "collision": '{ kind = "collision", d_min = 0.01 }',
    # both sites moving: one hand held where it is relative to the other (carrying a box)
    "relative": '{ kind = "relative", site = "tip", frame = "tip_l", goal = "position" }',
}
#: Back ends that take no hard goals (bounds only, or linear rows only).
NO_HARD = {
    "ccd", "dls", "dls-fixed", "fabrik", "jacobian-transpose", "nlopt-lbfgs", "nlopt-tnewton",
    "nlopt-var2", "nlopt-bobyqa", "nlopt-sbplx", "nlopt-mlsl", "restarts", "fastpath",
    "sqp-trust-region", "zhao-badler",
}  # fmt: skip
POSITION_ONLY = {"ccd", "fabrik"}
#: Inequality rows only: they take hard support and collision rows (inequalities), not the
#: equalities of a hard CM or relative position goal at the default hard_tolerance of 0.
INEQUALITY_ONLY = {"nlopt-mma", "nlopt-ccsaq"}


def expected_refusals() -> set[tuple[str, str]]:
    out = set()
    for kind in KINDS:
        for solver in solver_names():
            if solver in POSITION_ONLY:
                out.add((f"{kind}-soft", solver))
            if solver in NO_HARD or (solver in INEQUALITY_ONLY and kind in ("com", "relative")):
                out.add((f"{kind}-hard", solver))
    return out


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    d = tmp_path_factory.mktemp("kinds")
    (d / "arm.xml").write_text(MODEL)
    text = ['[experiment]\nname = "kinds"\ntime_limit = 1.0\n\n[[figures]]\nfile = "arm.xml"\n']
    for kind, table in KINDS.items():
        for hard in (False, True):
            text.append(
                f'[[goal_sets]]\nname = "{kind}-{"hard" if hard else "soft"}"\n'
                f'goals = ["position:tip", {table}]\n{"hard = [1]" if hard else ""}\ntargets = 1\n'
            )
    text += [f'[[solvers]]\nname = "{name}"\n' for name in solver_names()]
    (d / "kinds.toml").write_text("\n".join(text))
    return d / "kinds.toml"


def test_dry_run_refuses_exactly_the_back_ends_that_cannot_take_the_kind(config, capsys):
    refused = {(r.goal_set, r.solver_label) for r in find_refusals(load_config(config))}
    assert refused == expected_refusals()
    assert main(["run", str(config), "--dry-run", "--out", str(config.parent / "dry")]) == 0
    out = capsys.readouterr().out
    n = 8 * len(solver_names())
    assert f"{n} cases, {len(expected_refusals())} of them refused" in out


def test_every_back_end_not_refused_runs_the_kind(config):
    run_experiment(load_config(config), config.parent / "out", progress=False)
    res = pd.read_parquet(config.parent / "out" / "results.parquet")
    no = res[res.status == "refused"]
    refused = set(zip(no.goal_set, no.solver_label, strict=True))
    assert refused == expected_refusals()
    ran = res[res.status != "refused"]
    assert len(ran) == 8 * len(solver_names()) - len(expected_refusals())
    assert not (ran.status == "error").any(), ran[ran.status == "error"][
        ["goal_set", "solver_label"]
    ]
    # each goal set is met by some back end (from rest, one start: not every one finds it)
    met = ran[ran.success].groupby("goal_set").solver_label.apply(sorted)
    assert set(met.index) == {f"{k}-{h}" for k in KINDS for h in ("soft", "hard")}, met
