"""Every command and option of ``robodyn`` explains itself: a description per command, help
text per option and, where an option has a default, the default in its help; ``python -m
robodyn`` runs the same command."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from robodyn.cli import _parser, main


def commands():
    parser = _parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


def shown(value):
    """The ways a default may read in a help text."""
    if isinstance(value, (list, tuple)):
        return [" ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value), str(value)]
    if isinstance(value, float):
        return [f"{value:g}", str(value)]
    return [str(value)]


FLAGS = (argparse._StoreTrueAction, argparse._StoreFalseAction, argparse.BooleanOptionalAction)


@pytest.mark.parametrize("name", list(commands()))
def test_every_option_has_help_and_shows_its_default(name):
    parser = commands()[name]
    assert parser.description, f"robodyn {name} has no description"
    formatter = parser._get_formatter()
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        flag = "/".join(action.option_strings) or action.dest
        assert action.help, f"robodyn {name} {flag} has no help"
        if action.default is None or isinstance(action, FLAGS):
            continue  # nothing to show, or an on/off switch
        text = formatter._expand_help(action)
        assert "default" in text and any(s in text for s in shown(action.default)), (
            f"robodyn {name} {flag}: the help does not show its default {action.default!r}: {text}"
        )


def test_every_option_of_every_command_says_its_default_or_that_it_is_required():
    """Also the options whose default is None (argparse's "not given"): the help says what
    happens without them, as docs/cli.md promises; an on/off switch is off unless given."""
    missing = []
    for name, parser in commands().items():
        formatter = parser._get_formatter()
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, *FLAGS)) or not action.option_strings:
                continue  # --help, a switch, or ARM (a positional argument: always given)
            text = " ".join(formatter._expand_help(action).split())
            said = ("required",) if action.required else ("default", "required")
            if not any(word in text for word in said):
                missing.append(f"robodyn {name} {'/'.join(action.option_strings)}: {text!r}")
    assert not missing, "options whose help does not say its default:\n" + "\n".join(missing)


def test_the_motors_help_points_at_the_format(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "docs/actuators.md" in text and "README" not in text


def test_list_has_a_description(capsys):
    with pytest.raises(SystemExit):
        main(["list", "--help"])
    assert "textbook arms" in capsys.readouterr().out


@pytest.mark.slow
def test_python_dash_m_robodyn_runs_the_command():
    done = subprocess.run(
        [sys.executable, "-m", "robodyn", "list"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "elbow" in done.stdout.split()
    failed = subprocess.run(
        [sys.executable, "-m", "robodyn", "ik", "elbow"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert failed.returncode == 2 and "robodyn ik: error:" in failed.stderr
