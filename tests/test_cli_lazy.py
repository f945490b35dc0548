"""The CLI imports a command's module only when it runs; ``--help`` lists every command with
the short help the command itself declares."""

from __future__ import annotations

import subprocess
import sys

import click
from click.testing import CliRunner

from sdanc_ground.cli.main import _COMMANDS, cli

SHORT_HELP_LIMIT = 54
"""Characters of short help kept in ``_COMMANDS`` (one line in click's width-80 listing)."""


def test_lazy_short_help_matches_each_command() -> None:
    ctx = click.Context(cli)
    for name, (_, _, short) in _COMMANDS.items():
        command = cli.get_command(ctx, name)
        assert command is not None and command.name == name
        assert short == command.get_short_help_str(limit=SHORT_HELP_LIMIT), name


def test_help_lists_every_command_and_unknown_is_usage_error() -> None:
    result = CliRunner().invoke(cli, ["--help"])
    assert result.exit_code == 0
    for name in _COMMANDS:
        assert f"  {name} " in result.output
    assert CliRunner().invoke(cli, ["no-such-command"]).exit_code == 2


def test_help_imports_no_heavy_library() -> None:
    code = ("import sys; from sdanc_ground.cli.main import cli\n"
            "try:\n    cli(['--help'])\nexcept SystemExit:\n    pass\n"
            "heavy = ('numpy', 'pandas', 'matplotlib', 'mcap', 'cantools', 'importlib.metadata')\n"
            "print('loaded:' + ','.join(m for m in heavy if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    assert out.strip().splitlines()[-1] == "loaded:"


def test_version_is_looked_up_when_asked() -> None:
    import sdanc_ground

    result = CliRunner().invoke(cli, ["--version"])
    assert result.exit_code == 0
    assert result.output == f"sdanc-ground, version {sdanc_ground.__version__}\n"
    assert sdanc_ground.__version__ == sdanc_ground.software_version() != "0.0.0+unknown"
