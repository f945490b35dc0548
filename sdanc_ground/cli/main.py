"""The ``sdanc-ground`` command group. Commands are thin: parse, call the library, print."""

from __future__ import annotations

import click

from .. import __version__


@click.group()
@click.version_option(__version__, prog_name="sdanc-ground")
def cli() -> None:
    """Ground analysis for spin-stabilised spacecraft under the Galileo SDANC."""
