"""The ``sdanc-ground`` command group. Commands are thin: parse, call the library, print.

Exit codes: 0 done, 1 anomalies at or above --fail-on (replay) or a failed check, 2 usage,
3 input unreadable. Every ``SdancError`` becomes one line on stderr, never a traceback.
"""

from __future__ import annotations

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


@click.group(cls=_Group)
@click.version_option(__version__, prog_name="sdanc-ground")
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
