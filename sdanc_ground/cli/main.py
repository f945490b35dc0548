"""The ``sdanc-ground`` command group. Commands are thin: parse, call the library, print.

Exit codes: 0 done, 1 anomalies at or above --fail-on (replay) or a failed check, 2 usage,
3 input unreadable. Every ``SdancError``, every bad option and every failed write becomes one
line on stderr naming the file, key or option, never a traceback or click's usage block.
"""

from __future__ import annotations

import sys

import click

from .. import __version__
from ..errors import SdancError, UsageError

PROG = "sdanc-ground"


def _one_line(text: str) -> str:
    """A message on one line: a parser's multi-line text joined with '; '."""
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def _fail(message: str, exit_code: int) -> None:
    click.echo(f"{PROG}: error: {_one_line(message)}", err=True)
    sys.exit(exit_code)


class _Group(click.Group):
    """A click group that turns the toolkit's errors into one line and an exit code."""

    def main(self, *args, **kwargs):
        """Run in click's non-standalone mode so its usage errors become one line, exit 2."""
        kwargs["standalone_mode"] = False
        try:
            code = super().main(*args, **kwargs)
        except click.exceptions.NoArgsIsHelpError as exc:  # no arguments: show the help
            click.echo(exc.ctx.get_help() if exc.ctx is not None else exc.format_message())
            sys.exit(UsageError.exit_code)
        except click.ClickException as exc:  # bad option or argument: a usage error
            _fail(exc.format_message(), UsageError.exit_code)
        except click.Abort:
            _fail("aborted", UsageError.exit_code)
        sys.exit(code if isinstance(code, int) else 0)

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except SdancError as exc:
            _fail(str(exc), exc.exit_code)
        except OSError as exc:  # inputs are mapped where they are read: an output or a file
            where = f"{exc.filename}: " if exc.filename is not None else ""  # named by an option
            _fail(f"{where}{exc.strerror or exc}", UsageError.exit_code)


@click.group(cls=_Group)
@click.version_option(__version__, prog_name=PROG)
def cli() -> None:
    """Ground analysis for spin-stabilised spacecraft under the Galileo SDANC."""


def _register() -> None:
    from .detectors_cmd import detectors_cmd
    from .replay_cmd import replay_cmd
    from .simulate_cmd import scenarios_cmd, simulate_cmd
    from .validate_cmd import validate_cmd

    cli.add_command(simulate_cmd)
    cli.add_command(scenarios_cmd)
    cli.add_command(replay_cmd)
    cli.add_command(validate_cmd)
    cli.add_command(detectors_cmd)


_register()


def _register_telemetry() -> None:
    from .telemetry_cmds import convert_cmd, decode_cmd, inspect_cmd

    cli.add_command(inspect_cmd)
    cli.add_command(decode_cmd)
    cli.add_command(convert_cmd)


_register_telemetry()


def _register_campaign() -> None:
    from .campaign_cmd import campaign_cmd, campaigns_cmd, replay_batch_cmd

    cli.add_command(campaign_cmd)
    cli.add_command(campaigns_cmd)
    cli.add_command(replay_batch_cmd)


_register_campaign()
