"""The ``calibkit`` command: a thin layer over the library.

Subcommands are registered by name and imported only when run, so
``calibkit --help`` stays fast and never loads OpenCV, pinocchio, casadi,
rerun or pandas. Known errors (:class:`~calibkit.errors.CalibkitError`) become
one line ``calibkit: error: …`` and exit code 2; anything else is a bug and
keeps its traceback (exit 1).
"""

from __future__ import annotations

import importlib
import logging
import sys
import warnings
from typing import Any

import click

from calibkit import __version__
from calibkit.errors import CalibkitError, CalibkitWarning

#: name → (module, attribute, one-line help). Help text lives here so that listing
#: the commands imports nothing.
COMMANDS: dict[str, tuple[str, str, str]] = {
    "convert": (
        "calibkit.cli.convert",
        "convert",
        "Convert camera and pose files between formats.",
    ),
    "demo": ("calibkit.cli.demo", "demo", "Run the end-to-end demo on embedded synthetic data."),
    "evaluate": (
        "calibkit.cli.report",
        "evaluate",
        "Run localisation on a dataset with ground truth; error report.",
    ),
    "export": (
        "calibkit.cli.export",
        "export",
        "Export a hand-eye result for ROS 2, URDF or MoveIt.",
    ),
    "fk": ("calibkit.cli.kinematics", "fk", "Forward kinematics: joint values -> T_base_ee."),
    "fuse": (
        "calibkit.cli.fuse",
        "fuse",
        "Fuse per-frame points with an IMU: compensation, window, Kalman.",
    ),
    "handeye": (
        "calibkit.cli.handeye",
        "handeye",
        "Hand-eye calibration (eye-in-hand / eye-to-hand).",
    ),
    "inspect": ("calibkit.cli.inspect", "inspect", "Pretty-print and check a calibkit file."),
    "localize": (
        "calibkit.cli.localize",
        "localize",
        "Locate detected objects in 3D from depth (camera / base frame).",
    ),
    "intrinsics": (
        "calibkit.cli.intrinsics",
        "intrinsics",
        "Calibrate a camera (Zhang) from target images.",
    ),
    "report": (
        "calibkit.cli.report",
        "report",
        "Error statistics and report of a truth/prediction table.",
    ),
    "robot": (
        "calibkit.cli.kinematics",
        "robot",
        "Robot tables: list, show, convert DH/MD-H, check vs URDF.",
    ),
    "synth": ("calibkit.cli.synth", "synth", "Synthetic data with known ground truth."),
    "target": (
        "calibkit.cli.intrinsics",
        "target",
        "Calibration targets: render printable boards, show specs.",
    ),
}


class LazyGroup(click.Group):
    """A click group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(super().list_commands(ctx)) | set(COMMANDS))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name in COMMANDS:
            module, attr, _ = COMMANDS[cmd_name]
            cmd = getattr(importlib.import_module(module), attr)
            assert isinstance(cmd, click.Command)
            return cmd
        return super().get_command(ctx, cmd_name)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, COMMANDS[name][2]) for name in sorted(COMMANDS)]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


class _NoBar:
    """The part of tqdm's interface the commands use, doing nothing."""

    def __init__(self, total: int | None) -> None:
        self.total, self.n = total, 0

    def update(self, n: int = 1) -> None:
        self.n += n

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        pass


class State:
    """Options shared by every subcommand (``ctx.obj``)."""

    def __init__(self, quiet: bool = False, verbose: int = 0) -> None:
        self.quiet = quiet
        self.verbose = verbose

    def progress(self, total: int | None, desc: str) -> Any:
        """A tqdm bar on stderr; a no-op bar with ``--quiet`` or when stderr is not a
        terminal (tqdm is not even imported then: it costs 30 ms of start-up)."""
        if self.quiet or not sys.stderr.isatty():
            return _NoBar(total)
        from tqdm import tqdm

        return tqdm(total=total, desc=desc, leave=False, file=sys.stderr, unit="")

    def echo(self, text: str = "") -> None:
        """Print a result line on stdout (results always print; ``--quiet`` only hides chatter)."""
        click.echo(text)

    def info(self, text: str) -> None:
        """Chatter on stderr, hidden by ``--quiet``."""
        if not self.quiet:
            click.echo(text, err=True)


def _showwarning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    if issubclass(category, CalibkitWarning):
        click.echo(f"calibkit: warning: {' '.join(str(message).split())}", err=True)
    else:
        _default_showwarning(message, category, filename, lineno, file, line)


_default_showwarning = warnings.showwarning


EPILOG = """\b
Examples:
  calibkit demo                                  # the end-to-end demo
  calibkit inspect camera.yaml                   # check a camera file, with units
  calibkit convert camera.yaml camera.xml        # ROS YAML -> OpenCV XML
  calibkit convert poses.csv poses_T.csv --to matrix
"""


@click.group(cls=LazyGroup, epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="calibkit")
@click.option("-q", "--quiet", is_flag=True, help="No progress bars or chatter on stderr.")
@click.option("-v", "--verbose", count=True, help="More log output (-vv for debug).")
@click.pass_context
def cli(ctx: click.Context, quiet: bool, verbose: int) -> None:
    """calibkit: calibration and metrology for robot vision.

    Frames are in every transform name (T_base_ee maps ee-frame points into the
    base frame), metres and radians inside, quaternions [x, y, z, w].
    """
    ctx.obj = State(quiet=quiet, verbose=verbose)
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="calibkit: %(levelname)s: %(name)s: %(message)s")


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point; returns the exit code."""
    warnings.showwarning = _showwarning
    try:
        rv = cli.main(args=argv, prog_name="calibkit", standalone_mode=False)
    except CalibkitError as exc:
        click.echo(f"calibkit: error: {exc.one_line()}", err=True)
        return 2
    except click.exceptions.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.exceptions.Abort:
        click.echo("calibkit: aborted", err=True)
        return 130
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except KeyboardInterrupt:
        click.echo("calibkit: interrupted", err=True)
        return 130
    return rv if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
