"""``aros --help`` and every subcommand's ``--help`` describe every option and its default."""

from __future__ import annotations

import argparse

import pytest

from aros_sim import cli


def _parsers() -> dict[str, argparse.ArgumentParser]:
    """``aros`` and each of its subcommands, by name."""
    root = cli.build_parser()
    found = {"aros": root}
    for action in root._actions:  # argparse has no public accessor for its actions
        if isinstance(action, argparse._SubParsersAction):
            found.update({f"aros {name}": p for name, p in action.choices.items()})
    return found


def test_every_subcommand_is_listed():
    assert set(_parsers()) == {"aros", *(f"aros {c}" for c in
                                         ("info", "demo", "run", "sweep", "bench", "view"))}


@pytest.mark.parametrize("name", sorted(_parsers()))
def test_every_option_has_help_and_states_its_default(name):
    parser = _parsers()[name]
    assert parser.description or name == "aros", f"{name} has no description"
    for action in parser._actions:
        what = f"{name} {'/'.join(action.option_strings) or action.dest}"
        assert action.help and action.help is not argparse.SUPPRESS, f"{what}: no help"
        if isinstance(action, argparse._SubParsersAction):
            for sub in action._choices_actions:
                assert sub.help, f"aros {sub.dest}: no help line in aros --help"
            continue
        shown = parser._get_formatter()._expand_help(action)  # %(default)s filled in
        # An option with a real default (not None, off or the help/version actions) says it.
        real = not any(action.default is v for v in (None, False, argparse.SUPPRESS))
        if real and action.option_strings:
            assert "default" in shown, f"{what}: default {action.default!r} not in {shown!r}"


def test_help_exits_0_and_prints_every_option(capsys):
    for name, parser in _parsers().items():
        with pytest.raises(SystemExit) as exc:
            cli.main([*name.split()[1:], "--help"])
        assert exc.value.code == 0
        out = capsys.readouterr().out
        for action in parser._actions:
            for flag in action.option_strings:
                assert flag in out, f"{name} --help does not show {flag}"
