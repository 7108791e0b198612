"""Command-line interface: a thin layer over the library.

Every command validates its input before it computes or writes anything; a bad value, file or
option ends with exit status 2 and one line ``semiactive: error: ...`` on stderr (no
traceback). A simulation that fails (diverges, a step beyond the stable range, a NaN command)
ends with exit status 3 and one line ``semiactive: simulation failed: ...``; ``simulate`` then
writes nothing. A result folder is written whole or not at all
(:class:`semiactive.io.files.ResultFolder`).

One module per command (:mod:`.simulate`, :mod:`.paper`, :mod:`.benchmark`, :mod:`.mismatch`,
:mod:`.identify` with ``evaluate``, :mod:`.sweep`, :mod:`.controllers`) over one shared helper
(:mod:`.common`); this module holds the group and :func:`main`, which turns every error into its
exit status and one line.

Startup is kept short: these modules import only click and the light modules; numba, SciPy,
matplotlib and python-control are imported by the command that needs them.
"""

from __future__ import annotations

import os
import sys
import warnings

import click

from semiactive.cli.benchmark import benchmark
from semiactive.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_SIMULATION_FAILED,
    echo,
)
from semiactive.cli.controllers import list_controllers
from semiactive.cli.front import front
from semiactive.cli.identify import evaluate, identify
from semiactive.cli.maps import maps
from semiactive.cli.mismatch import mismatch
from semiactive.cli.paper import paper
from semiactive.cli.simulate import simulate
from semiactive.cli.sweep import sweep
from semiactive.core.errors import InputError, SimulationError

NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())
"""What click raises for a group called without a command (click >= 8.2; 8.1 exits)."""


def _version() -> str:
    from semiactive.core.version import __version__

    return __version__


def _show_version(ctx, _param, value) -> None:
    if value and not ctx.resilient_parsing:
        click.echo(f"semiactive {_version()}")
        ctx.exit()


class _Commands(click.Group):
    """The commands: Ctrl-C in one becomes click's ``Abort`` here, so that click's main
    passes it on to :func:`main` (one line) without its blank line first."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            raise click.exceptions.Abort() from None


@click.group(cls=_Commands, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--version", is_flag=True, expose_value=False, is_eager=True,
              callback=_show_version, help="Show the version and exit.")  # fmt: skip
def cli() -> None:
    """Semi-active MR-damper vehicle suspensions: simulate, identify, control."""


for command in (
    list_controllers,
    simulate,
    paper,
    benchmark,
    mismatch,
    front,
    maps,
    identify,
    evaluate,
    sweep,
):
    cli.add_command(command)


def _one_line_warnings(previous):
    """A ``warnings.showwarning`` that prints this package's warnings (its categories, or
    raised from its code) as one line ``semiactive: warning: ...`` and passes the others to
    ``previous``."""
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        ours = os.path.abspath(filename).startswith(package + os.sep)
        if category.__module__.startswith("semiactive") or ours:
            echo(f"semiactive: warning: {message}".replace("\n", " "))
        else:
            previous(message, category, filename, lineno, file, line)

    return show


def main(argv: list[str] | None = None) -> int:
    """Console entry point: returns the exit status (2 for any bad input, one line)."""
    from semiactive.models.envelope import forget_envelope_warnings

    forget_envelope_warnings()  # each command warns once of a damper outside its fit
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warnings(warnings.showwarning)
            rv = cli.main(args=argv, prog_name="semiactive", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except NO_ARGS_IS_HELP as exc:  # `semiactive` alone: its help, as --help prints it
        click.echo(exc.ctx.get_help() if exc.ctx is not None else exc.format_message())
        return 0
    except click.exceptions.Abort as exc:  # a new line first ends a terminal's "^C"
        lead = "\n" if getattr(sys.stderr, "isatty", lambda: False)() else ""
        echo(f"{lead}semiactive: interrupted" + (f"; {exc}" if str(exc) else
                                                   " (no result folder was replaced)"))  # fmt: skip
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        echo("semiactive: interrupted (no result folder was replaced)")
        return EXIT_INTERRUPTED
    except click.ClickException as exc:
        echo(f"semiactive: error: {exc.format_message()}".replace("\n", " "))
        return EXIT_BAD_INPUT
    except InputError as exc:
        echo(f"semiactive: error: {exc}".replace("\n", " "))
        return EXIT_BAD_INPUT
    except OSError as exc:
        echo(f"semiactive: error: {exc.filename or ''}: {exc.strerror or exc}")
        return EXIT_BAD_INPUT
    except SimulationError as exc:
        msg = str(exc) if str(exc).startswith("simulation failed") else f"simulation failed: {exc}"
        echo(f"semiactive: {msg}".replace("\n", " "))
        return EXIT_SIMULATION_FAILED
    return rv if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
