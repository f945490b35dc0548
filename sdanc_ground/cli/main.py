"""The ``sdanc-ground`` command group. Commands are thin: parse, call the library, print.

Exit codes: 0 done, 1 anomalies at or above --fail-on (replay) or a failed check, 2 usage,
3 input unreadable. Every ``SdancError`` becomes one line on stderr, never a traceback.
"""

from __future__ import annotations

from importlib import import_module

import click

from .. import __version__
from ..errors import SdancError


class _Group(click.Group):
    """A click group that turns the toolkit's errors into one line and an exit code."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except SdancError as exc:
            click.echo(f"sdanc-ground: error: {exc}", err=True)
            ctx.exit(exc.exit_code)
        except OSError as exc:
            click.echo(f"sdanc-ground: error: {exc}", err=True)
            ctx.exit(1)


_COMMANDS: dict[str, tuple[str, str, str]] = {
    "simulate": ("simulate_cmd", "simulate_cmd",
                 "Run SCENARIO (a built-in name or a TOML file) in..."),
    "scenarios": ("simulate_cmd", "scenarios_cmd",
                  "List the built-in scenarios, one line each."),
    "replay": ("replay_cmd", "replay_cmd",
               "Decode INPUT (MCAP or a CAN log), rerun the SDANC,..."),
    "validate": ("validate_cmd", "validate_cmd",
                 "Run the paper's cases; print claim, paper's value,..."),
    "detectors": ("detectors_cmd", "detectors_cmd",
                  "List the anomaly kinds (detector, severity) and..."),
    "inspect": ("telemetry_cmds", "inspect_cmd",
                "Format, schema version, time span, frames per kind..."),
    "decode": ("telemetry_cmds", "decode_cmd",
               "Decode INPUT into a table, one row per frame in..."),
    "convert": ("telemetry_cmds", "convert_cmd",
                "Convert a recording to another format (e.g."),
}
"""Command name -> (module in ``cli``, attribute, short help shown by ``--help``). The modules
are imported only when their command runs, so ``--help`` stays fast (issue 11: <= 0.5 s);
tests/test_cli_lazy.py checks each short help equals the command's own."""


class _LazyGroup(_Group):
    """A group whose commands are imported on first use (``_COMMANDS``)."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(_COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in _COMMANDS:
            return None
        module, attr, _ = _COMMANDS[cmd_name]
        return getattr(import_module(f"{__package__}.{module}"), attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, _COMMANDS[name][2]) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=_LazyGroup)
@click.version_option(__version__, prog_name="sdanc-ground")
def cli() -> None:
    """Ground analysis for spin-stabilised spacecraft under the Galileo SDANC."""
