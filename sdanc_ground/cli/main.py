"""The ``sdanc-ground`` command group. Commands are thin: parse, call the library, print.

Exit codes: 0 done, 1 anomalies at or above --fail-on (replay) or a failed check, 2 usage,
3 input unreadable. Every ``SdancError``, every bad option and every failed write becomes one
line on stderr naming the file, key or option, never a traceback or click's usage block.
"""

from __future__ import annotations

import os
import sys
from importlib import import_module

import click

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
        except BrokenPipeError:  # the reader of stdout left (``... | head``): nothing to say
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error
            sys.exit(0)
        except OSError as exc:  # inputs are mapped where they are read: an output or a file
            where = f"{exc.filename}: " if exc.filename is not None else ""  # named by an option
            _fail(f"{where}{exc.strerror or exc}", UsageError.exit_code)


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
    "campaign": ("campaign_cmd", "campaign_cmd",
                 "Run the campaign SPEC (a built-in name or a TOML..."),
    "campaigns": ("campaign_cmd", "campaigns_cmd",
                  "List the built-in campaigns, one line each."),
    "replay-batch": ("campaign_cmd", "replay_batch_cmd",
                     "Replay every INPUT recording on Dask: one row per..."),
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
@click.version_option(package_name="sdanc-ground", prog_name=PROG)
def cli() -> None:
    """Ground analysis for spin-stabilised spacecraft under the Galileo SDANC."""


def run() -> None:
    """The ``sdanc-ground`` console script: ``cli``, then an exit that skips the interpreter's
    teardown of its modules where nothing else runs in the process (no other thread, no child).

    The teardown is only finalizers and frees (pandas', scipy's and their two OpenBLAS
    libraries'): 0.37-0.43 s after a 1 h replay on a slow moment of the 2-core reference
    machine, 7 % of the command. By then every product is closed and every worker reaped; the
    streams are flushed and the ``atexit`` handlers run here, as a normal exit runs them. Tests
    call ``cli`` (through click's runner), which exits normally."""
    import atexit
    import multiprocessing
    import threading

    try:
        cli()
        code: int | str | None = 0
    except SystemExit as exc:
        code = exc.code
    if threading.active_count() > 1 or multiprocessing.active_children():
        sys.exit(code)
    if not isinstance(code, int):  # None or a message, as sys.exit treats them
        if code is not None:
            print(code, file=sys.stderr)
        code = 0 if code is None else 1
    for stream in (sys.stdout, sys.stderr):
        if stream is None:  # started with the stream closed
            continue
        try:
            stream.flush()
        except BrokenPipeError:  # the reader left: nothing more to say (as ``_Group.invoke``)
            continue
        except OSError:  # a full disk: the normal exit reports it as Python does
            sys.exit(code)
    atexit._run_exitfuncs()  # the handlers a normal exit would run (none of the teardown)
    os._exit(code)
