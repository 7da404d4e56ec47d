"""``nlpik figures``, ``nlpik fk`` and ``nlpik demo``, run in-process through ``nlpik.cli.main``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from nlpik.cli import main


def run_json(capsys, argv: list[str]):
    rc = main(argv)
    out = capsys.readouterr().out
    assert rc == 0, out
    return json.loads(out)


def run_error(capsys, argv: list[str]) -> str:
    rc = main(argv)
    captured = capsys.readouterr()
    assert rc == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    return lines[0]


def Rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def Ry(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_figures_json_lists_humanoid_with_at_least_50_dof(capsys):
    rows = {r["name"]: r for r in run_json(capsys, ["figures", "--json"])}
    assert {"chain-7", "humanoid", "humanoid-hands", "octopus-8x12", "panda"} <= set(rows)
    h = rows["humanoid"]
    assert h["available"] and h["dof"] >= 50
    assert "left_hand" in h["sites"] and h["joints"] > 0
    assert rows["chain-7"]["dof"] == 7 and rows["octopus-8x12"]["dof"] == 96


def test_figures_table_names_every_builtin(capsys):
    assert main(["figures"]) == 0
    out = capsys.readouterr().out
    for name in ("chain-7", "humanoid-hands", "octopus-8x12", "panda"):
        assert name in out


def test_fk_chain3_tip_at_zero_is_unit_x(capsys):
    doc = run_json(capsys, ["fk", "chain-3", "--q", "0,0,0", "--json"])
    assert doc["figure"] == "chain-3" and doc["dof"] == 3 and doc["q"] == [0.0, 0.0, 0.0]
    tip = doc["sites"]["tip"]
    np.testing.assert_allclose(tip["position"], [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(tip["rotation"], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(tip["e9"], [1, 0, 0, 1, 0, 0, 0, 1, 0], atol=1e-12)


@pytest.mark.parametrize("q", [(1.5708, 0.0), (0.3, -0.7), (-2.0, 1.1)])
def test_fk_chain2_matches_closed_form_z_then_y(capsys, q):
    t0, t1 = q
    doc = run_json(capsys, ["fk", "chain-2", f"--q={t0},{t1}", "--json"])
    # Links of 1/2 along x; joint 0 turns about z at the origin, joint 1 about y at (1/2, 0, 0).
    R = Rz(t0) @ Ry(t1)
    tip = Rz(t0) @ (np.array([0.5, 0, 0]) + Ry(t1) @ np.array([0.5, 0, 0]))
    site = doc["sites"]["tip"]
    np.testing.assert_allclose(site["position"], tip, atol=1e-12)
    np.testing.assert_allclose(site["rotation"], R, atol=1e-12)
    np.testing.assert_allclose(site["e9"], np.concatenate([tip, R[:, 0], R[:, 1]]), atol=1e-12)


def test_fk_quarter_turn_puts_chain2_tip_on_y(capsys):
    doc = run_json(capsys, ["fk", "chain-2", "--q", "1.5708,0", "--json"])
    np.testing.assert_allclose(doc["sites"]["tip"]["position"], [0, 1, 0], atol=1e-5)


def test_fk_set_changes_only_the_named_coordinate(capsys):
    doc = run_json(capsys, ["fk", "chain-2", "--joint", "j0=90deg", "--json", "--site", "tip"])
    assert list(doc["sites"]) == ["tip"]
    assert doc["q"] == pytest.approx([math.pi / 2, 0.0])
    np.testing.assert_allclose(doc["sites"]["tip"]["position"], [0, 1, 0], atol=1e-12)


def test_fk_set_applies_after_q_and_takes_a_whole_joint(capsys):
    doc = run_json(
        capsys,
        [
            "fk",
            "humanoid",
            "--joint",
            "left_elbow=-0.5",
            "--joint",
            "left_wrist=0.1,0.2",
            "--json",
            "--site",
            "left_hand,right_hand",
        ],
    )
    names = doc["dof_names"]
    q = dict(zip(names, doc["q"], strict=True))
    assert q["left_elbow"] == -0.5 and q["left_wrist[0]"] == 0.1 and q["left_wrist[1]"] == 0.2
    assert sum(v != 0 for v in doc["q"]) == 3
    assert set(doc["sites"]) == {"left_hand", "right_hand"}


def test_fk_defaults_to_rest_and_prints_a_table(capsys):
    assert main(["fk", "chain-3"]) == 0
    out = capsys.readouterr().out
    assert "rest pose" in out and "tip" in out and "+1.0000" in out


def test_fk_reads_q_from_npy_and_text(capsys, tmp_path):
    np.save(tmp_path / "q.npy", np.array([1.5708, 0.0]))
    (tmp_path / "q.txt").write_text("1.5708, 0.0\n")
    for f in ("q.npy", "q.txt"):
        doc = run_json(capsys, ["fk", "chain-2", "--q-file", str(tmp_path / f), "--json"])
        np.testing.assert_allclose(doc["sites"]["tip"]["position"], [0, 1, 0], atol=1e-5)


@pytest.mark.parametrize(
    "argv, words",
    [
        (["fk", "chain-3", "--q", "1,2"], ["2 values", "needs 3"]),
        (["fk", "chain-3", "--q", "0,nan,0"], ["non-finite", "j1"]),
        (["fk", "chain-3", "--q", "0,x,0"], ["'x'", "not a number"]),
        (["fk", "no-such-figure"], ["unknown built-in figure", "humanoid"]),
        (
            ["fk", "humanoid", "--joint", "elbow=1"],
            ["no coordinate 'elbow'", "left_elbow", "right_knee"],
        ),
        (["fk", "chain-3", "--joint", "j0"], ["NAME=VALUE"]),
        (["fk", "chain-3", "--joint", "j0=inf"], ["not finite"]),
        (["fk", "humanoid", "--joint", "left_wrist=1"], ["2 coordinate", "1 value"]),
        (["fk", "chain-3", "--site", "hand"], ["no site 'hand'", "tip"]),
    ],
)
def test_fk_bad_input_exits_2_with_one_line_naming_the_problem(capsys, argv, words):
    line = run_error(capsys, argv)
    assert line.startswith("nlpik fk: error:")
    for w in words:
        assert w in line


def test_fk_bad_q_file_shape_is_an_error(capsys, tmp_path):
    np.save(tmp_path / "q.npy", np.zeros((4, 2)))
    assert "4 rows" in run_error(capsys, ["fk", "chain-2", "--q-file", str(tmp_path / "q.npy")])


@pytest.mark.parametrize(
    "argv",
    [
        ["fk", "missing.urdf"],
        ["fk", "chain-2", "--q-file", "none.txt"],
        ["solve", "chain-2", "--goals", "none.toml"],
        ["render", "missing.bvh", "-o", "x.png"],
        ["run", "none.toml", "--dry-run"],
        ["report", "no-such-run"],
        ["animate", "none.toml", "--no-video"],
    ],
)
def test_a_missing_input_file_exits_3_naming_it(capsys, tmp_path, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 3
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and any(w in err for w in ("none", "missing", "no-such"))


def test_demo_writes_a_png_and_prints_end_effectors(capsys, tmp_path):
    assert main(["demo", "--out", str(tmp_path / "demo")]) == 0
    out = capsys.readouterr().out
    png = tmp_path / "demo" / "humanoid_poses.png"
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "left_hand" in out and "wave" in out


def test_fk_q_with_leading_minus_via_equals_sign(capsys):
    doc = run_json(capsys, ["fk", "chain-2", "--q=-1.5708,0", "--json"])
    np.testing.assert_allclose(doc["sites"]["tip"]["position"], [0, -1, 0], atol=1e-5)


def test_figures_describes_any_figure_file(capsys, tmp_path):
    from nlpik.figure.io import sample_path

    for spec, joints, sites in (
        (str(sample_path("two_link.urdf")), {"shoulder", "elbow"}, {"tool"}),
        (str(sample_path("walk.bvh")), {"Hips", "Hips_position"}, {"Hips_site"}),
        ("chain-3", {"j0", "j2"}, {"tip"}),
    ):
        doc = run_json(capsys, ["figures", spec, "--json"])
        assert joints <= {j["name"] for j in doc["joints"]}
        assert sites <= {s["name"] for s in doc["sites"]}
        assert doc["dof"] == sum(len(j["coordinates"]) for j in doc["joints"])
    doc = run_json(capsys, ["figures", str(sample_path("two_link.urdf")), "--json"])
    shoulder = next(j for j in doc["joints"] if j["name"] == "shoulder")
    assert shoulder["type"] == "revolute" and shoulder["lower"][0] == pytest.approx(-1.5, abs=0.1)
    assert main(["figures", str(sample_path("two_link.urdf"))]) == 0
    out = capsys.readouterr().out
    assert "2 DoF" in out and "shoulder" in out and "sites:" in out
