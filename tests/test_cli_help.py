"""Every ``antig`` command's ``--help`` explains each argument and ends with an example.

Issue 7 (help): a first-time user reads ``antig COMMAND --help``, so every argument must
have a help text that appears in the printed help, and the help must end with an
"Examples:" block whose lines are runnable ``antig COMMAND ...`` invocations. Commands added
later (sensitivity, maneuver limits, ...) are picked up automatically.
"""

import argparse
import contextlib
import io

import pytest

from antig.cli import build_parser, main


def _subparsers():
    parser = build_parser()
    for action in parser._actions:  # argparse has no public accessor for subparsers
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    raise AssertionError("antig has no subcommands")


COMMANDS = sorted(_subparsers())


def _help(argv):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    return buf.getvalue()


def test_the_known_commands_are_there():
    assert {"simulate", "solve", "validate", "walls"} <= set(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_help_ends_with_runnable_examples(command):
    text = _help([command, "--help"])
    assert "Examples:" in text or "Example:" in text, f"antig {command} --help has no example"
    tail = text[text.rindex("Example"):].splitlines()[1:]
    examples = [ln.strip() for ln in tail if ln.strip()]
    assert examples, command
    # the example block is the end of the help, and each line is an antig call of this
    # command (or of antig simulate, to run what the command wrote)
    assert all(ln.startswith("antig ") for ln in examples), examples
    assert any(ln.startswith(f"antig {command}") for ln in examples), examples


@pytest.mark.parametrize("command", COMMANDS)
def test_help_explains_every_argument(command):
    sub = _subparsers()[command]
    text = _help([command, "--help"])
    for action in sub._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        name = action.option_strings[0] if action.option_strings else (action.metavar or action.dest)
        assert name in text, f"antig {command} --help does not show {name}"
        assert action.help and len(action.help.split()) >= 3, \
            f"antig {command}: argument {name} has no explanation"


def test_top_level_help_lists_every_command_with_an_example():
    text = _help(["--help"])
    assert "Examples:" in text
    for command in COMMANDS:
        assert f"antig {command}" in text, f"antig --help has no example of {command}"
