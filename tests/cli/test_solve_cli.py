"""``nlpik solvers`` and ``nlpik solve``, run in-process through ``nlpik.cli.main``.

The reference is chain-3's closed form (links of 1/3 m along x, joint axes z, y, z), written here
independently of nlpik's FK; targets come from it at known joint vectors, so they are reachable.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.cli import main
from nlpik.cli.options import parse_setting_value

L = 1.0 / 3.0
Q_STAR = np.array([0.4, -0.7, 1.1])


def Rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def Ry(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def chain3_tip(q) -> tuple[np.ndarray, np.ndarray]:
    """(position, rotation) of chain-3's tip by the closed form."""
    a, b, c = q
    x = np.array([L, 0.0, 0.0])
    R0, R1, R2 = Rz(a), Rz(a) @ Ry(b), Rz(a) @ Ry(b) @ Rz(c)
    return R0 @ x + R1 @ x + R2 @ x, R2


def vec(v) -> str:
    return ",".join(repr(float(x)) for x in v)


def run(capsys, argv: list[str]) -> tuple[int, dict]:
    rc = main(argv)
    out = capsys.readouterr().out
    return rc, json.loads(out)


def run_error(capsys, argv: list[str]) -> str:
    rc = main(argv)
    captured = capsys.readouterr()
    assert rc == 2, captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    return lines[0]


def test_closed_form_agrees_with_nlpik_fk_at_the_reference_joints(capsys):
    rc, doc = run(capsys, ["fk", "chain-3", "--q", vec(Q_STAR), "--site", "tip", "--json"])
    assert rc == 0
    p, R = chain3_tip(Q_STAR)
    np.testing.assert_allclose(doc["sites"]["tip"]["position"], p, atol=1e-12)
    np.testing.assert_allclose(doc["sites"]["tip"]["rotation"], R, atol=1e-12)


def test_solve_position_goal_reaches_a_reachable_target(capsys):
    target, _ = chain3_tip(Q_STAR)
    rc, doc = run(capsys, ["solve", "chain-3", "--goal", f"position:tip:{vec(target)}", "--json"])
    assert rc == 0 and doc["success"] and doc["status"] == "success"
    # the default back end
    assert doc["solver"] == "auto" and doc["raw_status"].startswith("fastpath/")
    assert doc["dof_names"] == ["j0", "j1", "j2"]
    assert doc["goals"][0]["name"] == "position:tip" and doc["goals"][0]["hard"] is False
    assert doc["iterations"] > 0 and doc["solve_time"] > 0 and doc["setup_time"] >= 0
    p, _ = chain3_tip(doc["q"])
    assert np.linalg.norm(p - target) < 1e-3
    assert doc["goal_errors"][0]["position"] < 1e-3


def test_solve_pose_goal_given_as_quaternion(capsys):
    target, R = chain3_tip(Q_STAR)
    w_last = Rotation.from_matrix(R).as_quat()  # (x, y, z, w)
    quat = np.roll(w_last, 1)  # (w, x, y, z)
    rc, doc = run(
        capsys,
        [
            "solve",
            "chain-3",
            "--goal",
            f"pose:tip:{vec(target)}:{vec(quat)}",
            "--q",
            "0.3,-0.5,0.9",
            "--json",
        ],
    )
    assert rc == 0 and doc["success"], doc["status"]
    p, Rq = chain3_tip(doc["q"])
    assert np.linalg.norm(p - target) < 1e-3
    angle = Rotation.from_matrix(Rq.T @ R).magnitude()
    assert angle < 1e-2
    assert doc["goals"][0]["kind"] == "pose"


def test_hard_goal_and_settings_from_the_command_line(capsys):
    target, _ = chain3_tip(Q_STAR)
    rc, doc = run(
        capsys,
        [
            "solve",
            "chain-3",
            "--goal",
            f"position:tip:{vec(target)}!",
            "--solver",
            "ipopt",
            "--setting",
            "tol=1e-9",
            "--setting",
            "options.mu_strategy=adaptive",
            "--max-iter",
            "80",
            "--json",
        ],
    )
    assert rc == 0 and doc["success"]
    assert doc["goals"][0]["hard"] is True
    assert doc["settings"]["max_iter"] == 80 and doc["settings"]["tol"] == 1e-9
    assert doc["settings"]["options"]["mu_strategy"] == "adaptive"
    p, _ = chain3_tip(doc["q"])
    assert np.linalg.norm(p - target) < 1e-3


def test_goals_from_a_toml_file_and_a_random_start(capsys, tmp_path):
    target, _ = chain3_tip(Q_STAR)
    path = tmp_path / "goals.toml"
    path.write_text(f'[[goal]]\nkind = "position"\nsite = "tip"\ntarget = [{vec(target)}]\n')
    rc, doc = run(capsys, ["solve", "chain-3", "--goals", str(path), "--q", "random:1", "--json"])
    assert doc["q0_kind"] == "random (seed 1)"
    np.testing.assert_allclose(doc["q0"], np.random.default_rng(1).uniform(-2.6, 2.6, 3))
    if rc == 0:  # a limit-bound random start may end in a local minimum; then status says so
        assert np.linalg.norm(chain3_tip(doc["q"])[0] - target) < 1e-3
    else:
        assert rc == 1 and doc["status"] != "success"


def test_unreachable_target_exits_1_with_a_failure_status(capsys):
    rc, doc = run(capsys, ["solve", "chain-3", "--goal", "position:tip:3,2,1", "--json"])
    assert rc == 1
    assert doc["success"] is False and doc["status"] != "success"
    assert doc["goal_errors"][0]["position"] > 1.0  # |target| = 3.74 m, reach 1 m


def test_solve_table_shows_joints_status_and_errors(capsys):
    target, _ = chain3_tip(Q_STAR)
    assert main(["solve", "chain-3", "--goal", f"position:tip:{vec(target)}"]) == 0
    out = capsys.readouterr().out
    for text in (
        "status success",
        "j0",
        "j2",
        "position:tip",
        "position [m]",
        "iterations",
        "solve",
        "setup",
    ):
        assert text in out


def test_solvers_json_lists_ipopt_with_its_properties(capsys):
    rc = main(["solvers", "--json"])
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rc == 0 and "ipopt" in rows
    r = rows["ipopt"]
    assert r["available"] is True and r["constraints"] is True and r["family"] == "nlp"
    assert r["goal_kinds"] is None and r["description"]
    for row in rows.values():
        assert set(row) >= {
            "name",
            "family",
            "description",
            "constraints",
            "goal_kinds",
            "available",
            "reason",
        }


def test_solvers_table_names_ipopt(capsys):
    assert main(["solvers"]) == 0
    assert "ipopt" in capsys.readouterr().out


def test_unknown_solver_lists_the_valid_names(capsys):
    msg = run_error(
        capsys, ["solve", "chain-3", "--goal", "position:tip:0.5,0,0", "--solver", "nope"]
    )
    assert "unknown solver 'nope'" in msg and "'ipopt'" in msg


def test_unknown_site_lists_the_valid_sites(capsys):
    msg = run_error(capsys, ["solve", "chain-3", "--goal", "position:hand:0.5,0,0"])
    assert "no site 'hand'" in msg and "'tip'" in msg and "'base'" in msg


@pytest.mark.parametrize(
    "spec, form",
    [
        ("posit:tip:0.5,0,0", "pose:SITE:x,y,z:qw,qx,qy,qz"),
        ("pose:tip:0.5,0,0", "pose:SITE:x,y,z:qw,qx,qy,qz"),
        ("position:tip:0.5,0", "3 numbers"),
        ("position:tip:a,b,c", "comma-separated numbers"),
    ],
)
def test_malformed_goal_spec_names_the_valid_forms(capsys, spec, form):
    msg = run_error(capsys, ["solve", "chain-3", "--goal", spec])
    assert form in msg


@pytest.mark.parametrize(
    "argv, text",
    [
        (["--setting", "foo=1"], "unknown setting 'foo'"),
        (["--setting", "max_iter"], "expected KEY=VALUE"),
        (["--q", "random"], "random:SEED"),
        (["--q", "1,2"], "--q has 2 values"),
        (["--q", "upright"], "valid forms"),
    ],
)
def test_bad_settings_and_start_points_exit_2(capsys, argv, text):
    msg = run_error(capsys, ["solve", "chain-3", "--goal", "position:tip:0.5,0,0", *argv])
    assert text in msg


def test_no_goal_is_an_error(capsys):
    assert "no goals" in run_error(capsys, ["solve", "chain-3"])


def test_setting_values_parse_as_json_or_toml_scalars():
    assert parse_setting_value("1e-8") == 1e-8 and parse_setting_value("50") == 50
    assert parse_setting_value("true") is True and parse_setting_value("null") is None
    assert (
        parse_setting_value('"exact"') == "exact" and parse_setting_value("adaptive") == "adaptive"
    )
    assert parse_setting_value("{a = 1}") == {"a": 1} and parse_setting_value("[1, 2]") == [1, 2]


def _registered(pred):
    from nlpik.cli.solve import solver_rows

    return next((r for r in solver_rows() if r["available"] and pred(r)), None)


def test_hard_goal_with_a_solver_without_constraints_is_refused(capsys):
    row = _registered(lambda r: not r["constraints"])
    if row is None:
        pytest.skip("no registered back end without constraint handling")
    msg = run_error(
        capsys, ["solve", "chain-3", "--goal", "position:tip:0.5,0.2,0!", "--solver", row["name"]]
    )
    assert (
        "takes soft goals and joint limits" in msg
        and "hard goals ['position:tip']" in msg
        and "'ipopt'" in msg
    )


def test_goal_kind_outside_a_solvers_goal_kinds_is_refused(capsys):
    row = _registered(lambda r: r["goal_kinds"] and "aim" not in r["goal_kinds"])
    if row is None:
        pytest.skip("no registered back end restricted to some goal kinds")
    msg = run_error(
        capsys, ["solve", "chain-3", "--goal", "aim:tip:1,1,0", "--solver", row["name"]]
    )
    assert (
        f"takes goal kinds {', '.join(repr(k) for k in row['goal_kinds'])} only" in msg
        and "'aim:tip'" in msg
    )
