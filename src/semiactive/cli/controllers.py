"""``semiactive controllers``: the registered controllers."""

from __future__ import annotations

import click

from semiactive.control.registry import CONTROLLERS


@click.command("controllers")
def list_controllers() -> None:
    """List the registered controllers (any other: --controller package.module:ClassName)."""
    for e in CONTROLLERS:
        cars = "any car" if e.vehicles is None else " / ".join(e.vehicles) + " car"
        click.echo(f"{e.name:20s} {cars:14s} {e.summary}")
