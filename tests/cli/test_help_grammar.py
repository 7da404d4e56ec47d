"""One grammar for the command line: every command's ``--help`` runs, and an option that several
commands take means the same in each (same name, metavar, default and help), with
``--joint`` for joint coordinates and ``--setting`` for solver settings everywhere; every
command that solves defaults to ``auto`` and says so.
"""

from __future__ import annotations

import argparse

import pytest

from nlpik.cli import build_parser, main

#: Shared options whose help must be word for word the same in every command.
SAME_HELP = (
    "--floating",
    "--free-mimic",
    "--goal",
    "--goals",
    "--joint",
    "--time-limit",
    "--size",
    "--json",
    "--quiet",
)
#: Options several commands take with a meaning of their own (an output, a count; --set and
#: --solver are checked by the tests below).
OWN_MEANING = ("-o", "--out", "--fps", "--workers", "--resume", "--max-iter", "--set", "--solver")


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _options() -> dict[str, dict[str, argparse.Action]]:
    out: dict[str, dict[str, argparse.Action]] = {}
    for name, p in _commands().items():
        for a in p._actions:
            if a.help == argparse.SUPPRESS:
                continue
            for s in a.option_strings:
                out.setdefault(s, {})[name] = a
    return out


@pytest.mark.parametrize("command", sorted(_commands()))
def test_every_command_prints_its_help(capsys, command):
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: nlpik {command}") and len(text) > 200


def test_shared_options_agree_in_every_command():
    wrong = []
    for option, by_command in _options().items():
        if len(by_command) < 2 or option in ("-h", "--help"):
            continue
        looks = {
            cmd: (type(a).__name__, a.metavar, repr(a.default), a.nargs)
            for cmd, a in by_command.items()
        }
        if option not in OWN_MEANING and len(set(looks.values())) > 1:
            wrong.append(f"{option}: {looks}")
        if option in SAME_HELP and len({a.help for a in by_command.values()}) > 1:
            wrong.append(f"{option}: help differs in {sorted(by_command)}")
    assert not wrong, "\n".join(wrong)


def test_joint_coordinates_and_solver_settings_have_one_name_each():
    options = _options()
    for cmd, a in options["--joint"].items():
        assert "joint coordinate" in a.help, cmd
    for cmd, a in options["--setting"].items():
        assert a.help.startswith("one solver setting"), cmd
    assert set(options["--set"]) == {"run", "animate"}  # config keys only
    for a in options["--set"].values():
        assert a.help.startswith("override a config value by dotted key path")
    for cmd, a in options["--q"].items():
        assert "'rest', 'random:SEED' or a comma-separated joint vector" in a.help, cmd


def test_every_command_that_solves_defaults_to_auto_and_says_so():
    for cmd, a in _options()["--solver"].items():
        if cmd == "animate":  # the config's ik.solver, whose default is auto
            assert a.default is None and "default is auto" in a.help
        else:
            assert a.default == "auto" and "default: auto" in a.help, cmd


@pytest.mark.parametrize(
    "argv", [["fk", "chain-3", "--set", "j0=1"], ["solve", "chain-3", "--q0", "rest"]]
)
def test_the_old_option_names_say_what_replaced_them(capsys, argv):
    with pytest.raises(SystemExit) as done:
        main(argv)
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert "--joint NAME=VALUE" in err and "--setting KEY=VALUE" in err
