"""The ``icpl`` entry point: one module per subcommand, only the one run imported."""

import importlib
import subprocess
import sys

import pytest

from server.cli import COMMANDS, build_parser, command_module, main


def test_every_subcommand_is_found_by_its_name():
    for module_name in COMMANDS:
        name = importlib.import_module(module_name).NAME
        assert command_module(name) == module_name
    assert command_module("check_study") is None and command_module("nope") is None


def test_a_subcommand_parses_alone_as_among_all():
    words = ["simulate", "--experiment", "figure3", "--configs", "3", "--quiet"]
    alone, among_all = build_parser("simulate").parse_args(words), build_parser().parse_args(words)
    assert vars(alone) == vars(among_all)


def test_running_the_simulate_command_imports_no_other_subcommand():
    code = (
        "import sys; from server.cli import build_parser; build_parser('simulate');"
        "print(sorted(m for m in sys.modules if m.startswith('server.commands.')))"
    )
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "['server.commands.simulate']"


def test_an_unknown_command_is_refused_with_every_command_listed(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["simulat"])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert "invalid choice: 'simulat'" in error and "check-study" in error and "serve" in error
