"""``nlpik batch`` in-process: target files in, one Parquet row per target out, checked against
chain-3's closed-form FK (links of 1/3 m along x, joint axes z, y, z) written here."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation

from nlpik.cli import main

L = 1.0 / 3.0
POSE = ["tip.x", "tip.y", "tip.z", "tip.qw", "tip.qx", "tip.qy", "tip.qz"]


def tip(q):
    a, b, c = q
    Rz = lambda t: Rotation.from_rotvec([0, 0, t])  # noqa: E731
    Ry = lambda t: Rotation.from_rotvec([0, t, 0])  # noqa: E731
    R0, R1, R2 = Rz(a), Rz(a) * Ry(b), Rz(a) * Ry(b) * Rz(c)
    x = np.array([L, 0.0, 0.0])
    return R0.apply(x) + R1.apply(x) + R2.apply(x), R2


def _check_rows(table):
    """Every solved row's joints put the tip on its target (closed form, scipy angles)."""
    rows = table.to_pylist()
    assert rows
    for r in rows:
        if not r["success"]:
            continue
        p, R = tip(r["q"])
        assert math.dist(p, [r["tip.x"], r["tip.y"], r["tip.z"]]) <= 1e-3
        goal = Rotation.from_quat([r["tip.qx"], r["tip.qy"], r["tip.qz"], r["tip.qw"]])
        assert (goal.inv() * R).magnitude() <= 1e-2
        assert r["err_position"] <= 1e-3


def test_random_targets_to_parquet(tmp_path, capsys):
    out = tmp_path / "r.parquet"
    code = main(
        [
            "batch",
            "chain-3",
            "--goals-template",
            "pose:tip",
            "--random",
            "40",
            "--seed",
            "3",
            "--out",
            str(out),
            "--quiet",
            "--json",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["targets"] == 40 and summary["success_rate"] == 1.0
    table = pq.read_table(out)
    assert table.column_names[:8] == ["target", *POSE]
    _check_rows(table)


def test_a_csv_target_file_and_its_bad_rows(tmp_path, capsys):
    rng = np.random.default_rng(5)
    qs = rng.uniform(-2, 2, size=(12, 3))
    cols = {name: [] for name in POSE}
    for q in qs:
        p, R = tip(q)
        x, y, z, w = R.as_quat()
        for name, v in zip(POSE, [*p, w, x, y, z], strict=True):
            cols[name].append(v)
    cols["tip.qw"][4] = 2.0  # not a unit quaternion
    cols["tip.x"][7] = float("nan")
    path = tmp_path / "t.csv"
    pcsv.write_csv(pa.table(cols), path)
    out = tmp_path / "r.parquet"
    args = [
        "batch",
        "chain-3",
        "--goals-template",
        "pose:tip",
        "--targets",
        str(path),
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "quaternion not of unit length in rows [4]" in err and not out.exists()
    assert main([*args, "--bad-rows", "mark"]) == 0
    table = pq.read_table(out)
    status = table.column("status").to_pylist()
    assert status[4] == status[7] == "refused"
    assert table.column("reason").to_pylist()[4] == "bad input: tip: quaternion not of unit length"
    assert table.column("reason").to_pylist()[7] == "bad input: non-finite target"
    assert sum(s == "success" for s in status) == 10
    _check_rows(table)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--goals-template", "pose:tip", "--targets", "MISSING.parquet"], "MISSING.parquet"),
        (["--goals-template", "pose:nose", "--random", "3"], "no site 'nose'"),
        (["--random", "3"], "--goals-template KIND:SITE"),
        (
            ["--goals-template", "pose:tip", "--random", "3", "--setting", "time_limit=1"],
            "time_limit is not taken",
        ),
    ],
)
def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, extra, match):
    code = main(["batch", "chain-3", *extra, "--out", str(tmp_path / "r.parquet"), "--quiet"])
    err = capsys.readouterr().err
    assert code in (2, 3) and match in err and len(err.strip().splitlines()) == 1


def test_missing_columns_are_named(tmp_path, capsys):
    path = tmp_path / "t.parquet"
    pq.write_table(pa.table({"tip.x": [0.1], "tip.y": [0.2]}), path)
    code = main(
        [
            "batch",
            "chain-3",
            "--goals-template",
            "pose:tip",
            "--targets",
            str(path),
            "--out",
            str(tmp_path / "r.parquet"),
            "--quiet",
        ]
    )
    assert code == 2
    assert "missing target column(s) ['tip.z', 'tip.qw'" in capsys.readouterr().err
