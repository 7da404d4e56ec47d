"""``nlpik solve --tolerance``: the errors come back within the tolerance asked for (recomputed here
from the printed joints), and a bad tolerance is a one-line error with exit code 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.cli import main
from nlpik.figure.builtin import chain
from nlpik.kinematics.fk import kinematics

FIG = chain(7)


def test_solve_returns_errors_within_the_tolerance_asked_for(capsys):
    q_true = np.linspace(-0.4, 0.5, FIG.dof)
    T = kinematics(FIG).pose(q_true, "tip")
    w, x, y, z = Rotation.from_matrix(T[:3, :3]).as_quat(scalar_first=True)
    spec = "pose:tip:" + ",".join(repr(float(v)) for v in T[:3, 3])
    spec += ":" + ",".join(repr(float(v)) for v in (w, x, y, z))
    args = ["solve", "chain", "--goal", spec, "--json"]
    assert main([*args, "--tolerance", "position=1e-9", "--tolerance", "orientation=1e-9"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["tolerances"]["position"] == 1e-9 and doc["tolerances"]["orientation"] == 1e-9
    got = kinematics(FIG).pose(np.array(doc["q"]), "tip")
    assert np.linalg.norm(got[:3, 3] - T[:3, 3]) <= 1e-9
    turn = Rotation.from_matrix(T[:3, :3]).inv() * Rotation.from_matrix(got[:3, :3])
    assert turn.magnitude() <= 1e-9 * (1 + 1e-6)
    assert doc["raw_status"] == "fastpath/certified"  # the criterion that stopped it


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("position=0", "tolerance 'position' must be a number > 0 [m]"),
        ("orientation=-1", "tolerance 'orientation' must be a number > 0 [rad]"),
        ("position=nan", "tolerance 'position' must be a number > 0 [m]"),
        ("speed=1", "unknown tolerance 'speed'"),
        ("position", "--tolerance takes MEASURE=VALUE"),
    ],
)
def test_a_bad_tolerance_is_one_line_and_exit_code_2(capsys, item, message):
    code = main(["solve", "chain", "--goal", "position:tip:0.5,0.3,0.2", "--tolerance", item])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1
