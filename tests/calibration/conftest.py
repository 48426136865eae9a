import importlib

import pytest


@pytest.fixture
def fab_main(monkeypatch):
    """fab.cli.main with only the calibrate subcommand wired (other subcommands are other people's work)."""
    cli = importlib.import_module("fab.cli")
    monkeypatch.setattr(cli, "COMMANDS", {"calibrate": "fab.cmd_calibrate"})
    return cli.main
