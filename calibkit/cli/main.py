"""The ``calibkit`` command: a thin layer over the library.

Subcommands are registered by name and imported only when run, so
``calibkit --help`` stays fast and never loads OpenCV, pinocchio, casadi,
rerun or pandas. Errors the user can cause (:class:`~calibkit.errors.CalibkitError`,
usage errors, file-system errors, running out of memory) become one line
``calibkit: error: …`` and exit code 2; anything else is a bug and keeps its
traceback (exit 1).
"""

from __future__ import annotations

import importlib
import logging
import sys
import warnings
from collections.abc import Sequence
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


class Progress:
    """A progress bar on stderr, called as ``bar(done, total)``; a no-op with ``--quiet``
    or when stderr is not a terminal (tqdm is not even imported then: 30 ms of start-up)."""

    def __init__(self, desc: str, *, enabled: bool) -> None:
        self.desc, self.enabled = desc, enabled
        self._bar: Any = None

    def __call__(self, done: int, total: int | None = None) -> None:
        if not self.enabled:
            return
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=self.desc, leave=False, file=sys.stderr, unit="")
        self._bar.total = total
        self._bar.n = done
        self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class State:
    """Options shared by every subcommand (``ctx.obj``) and the command line itself."""

    def __init__(self, quiet: bool = False, verbose: int = 0, command: str = "calibkit") -> None:
        self.quiet = quiet
        self.verbose = verbose
        self.command = command

    def outputs(self, inputs: Sequence[Any] = (), *, force: bool = False) -> Any:
        """An :class:`~calibkit.paths.OutputPlan` for this command's outputs: each is
        checked when planned (before computing) and all are written together."""
        from calibkit.paths import OutputPlan

        return OutputPlan(inputs, force=force)

    def provenance(self, inputs: Sequence[Any] = ()) -> dict[str, Any]:
        """How an output of this command was made (version, time, command, input hashes)."""
        from calibkit.io import provenance

        return provenance([p for p in inputs if p], command=self.command)

    def progress(self, total: int | None, desc: str) -> Progress:
        """A :class:`Progress` bar (``total`` is set by the first call)."""
        return Progress(desc, enabled=not self.quiet and sys.stderr.isatty())

    def echo(self, text: str = "") -> None:
        """Print a result line on stdout (results always print; ``--quiet`` only hides chatter)."""
        click.echo(text)

    def summary(self, lines: Sequence[str]) -> None:
        """The summary of a command that writes files: on stdout (on stderr when an output
        goes to standard output, ``-o -``); with ``--quiet`` only its warnings and failed
        checks (``FAIL …``, ``verdict: FAIL``), on stderr (the files are the result, the
        summary is chatter; an exit code 3 is never silent)."""
        from calibkit.paths import writes_stdout

        to_err = writes_stdout()
        for line in lines:
            if not self.quiet:
                click.echo(line, err=to_err)
            elif "WARNING" in line or line.lstrip().startswith(("FAIL", "verdict: FAIL")):
                click.echo(line.strip(), err=True)  # a failed check always says why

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

#: Global options a user may also type after the command (``calibkit intrinsics … -q``).
_GLOBAL_FLAGS = {
    "-q": "quiet",
    "--quiet": "quiet",
    "-v": "verbose",
    "--verbose": "verbose",
    "-vv": "vv",
}


def _hoist_global_flags(args: list[str]) -> list[str]:
    """Move ``-q/--quiet`` and ``-v/-vv/--verbose`` typed after the command in front of it,
    where click expects them (everything after a ``--`` is left alone)."""
    if "--" in args:
        cut = args.index("--")
        head, tail = args[:cut], args[cut:]
    else:
        head, tail = args, []
    cmd = next((i for i, a in enumerate(head) if not a.startswith("-")), None)
    if cmd is None:
        return args
    moved = [a for a in head[cmd + 1 :] if a in _GLOBAL_FLAGS]
    rest = [a for a in head[cmd + 1 :] if a not in _GLOBAL_FLAGS]
    return head[:cmd] + moved + head[cmd : cmd + 1] + rest + tail


EPILOG = """\b
Examples:
  calibkit demo                                  # the end-to-end demo
  calibkit inspect camera.yaml                   # check a camera file, with units
  calibkit convert camera.yaml camera.xml        # ROS YAML -> OpenCV XML
  calibkit convert poses.csv poses_T.csv --to matrix

\b
Exit codes: 0 done; 2 bad input or degenerate data (one line on stderr);
3 a check failed (report limits, robot check); 130 interrupted, 143 terminated
(no output left behind); 1 a bug in calibkit.
-q and -v may also follow the command.
"""


@click.group(cls=LazyGroup, epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="calibkit")
@click.option(
    "-q", "--quiet", is_flag=True,
    help="No progress bars, chatter or summaries of written files (warnings and errors still "
    "print); commands whose output is what they print (inspect, export, robot show) print it.",
)  # fmt: skip
@click.option("-v", "--verbose", count=True, help="More log output (-vv for debug).")
@click.pass_context
def cli(ctx: click.Context, quiet: bool, verbose: int) -> None:
    """calibkit: calibration and metrology for robot vision.

    Frames are in every transform name (T_base_ee maps ee-frame points into the
    base frame), metres and radians inside, quaternions [x, y, z, w].
    """
    command = ctx.obj.command if isinstance(ctx.obj, State) else "calibkit"
    ctx.obj = State(quiet=quiet, verbose=verbose, command=command)
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="calibkit: %(levelname)s: %(name)s: %(message)s")


class Terminated(BaseException):
    """SIGTERM arrived: unwinds like Ctrl-C, so every temporary output is removed."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated()


def _usage_line(exc: click.exceptions.UsageError) -> str:
    """A click usage error as one line naming the command's help."""
    where = exc.ctx.command_path if exc.ctx is not None else "calibkit"
    return f"{' '.join(exc.format_message().split())} (see {where} --help)"


def _os_error_line(exc: OSError) -> str:
    """An operating-system error as one line: the file and the reason."""
    import errno

    name = exc.filename if exc.filename is not None else ""
    reason = exc.strerror or str(exc)
    if exc.errno in (errno.EACCES, errno.EPERM):
        reason = f"no permission ({reason})"
    elif exc.errno == errno.ENOSPC:
        reason = "no space left on the device"
    return f"{name}: {reason}" if name else reason


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point; returns the exit code (0 ok, 1 a bug in calibkit,
    2 bad input or degenerate data, 3 a check that failed: a report's limits, a URDF
    comparison; 130 interrupted, 143 terminated).

    Every error the user can cause is one line ``calibkit: error: …`` and exit 2: a
    calibkit error, a usage error, a file-system error (permission, no space), running
    out of memory. SIGTERM, like Ctrl-C, unwinds the command, so its temporary outputs go.
    """
    import shlex
    import signal
    import threading

    from calibkit.paths import reset_stdout_flag

    reset_stdout_flag()
    args = list(sys.argv[1:] if argv is None else argv)
    args = _hoist_global_flags(args)
    main_thread = threading.current_thread() is threading.main_thread()
    old_term = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None

    def fail(text: str) -> int:
        click.echo(f"calibkit: error: {text}", err=True)
        return 2

    try:
        with warnings.catch_warnings():
            warnings.showwarning = _showwarning
            try:
                rv = cli.main(
                    args=args,
                    prog_name="calibkit",
                    standalone_mode=False,
                    obj=State(command=shlex.join(["calibkit", *args])),
                )
            except CalibkitError as exc:
                return fail(exc.one_line())
            except click.exceptions.UsageError as exc:
                return fail(_usage_line(exc))
            except click.exceptions.ClickException as exc:
                return fail(" ".join(exc.format_message().split()))
            except click.exceptions.Abort:
                click.echo("calibkit: aborted", err=True)
                return 130
            except click.exceptions.Exit as exc:
                return exc.exit_code
            except KeyboardInterrupt:
                click.echo("calibkit: interrupted", err=True)
                return 130
            except Terminated:
                click.echo("calibkit: terminated", err=True)
                return 143
            except OSError as exc:
                return fail(_os_error_line(exc))
            except MemoryError:
                return fail("out of memory: the input is larger than this machine can hold")
            except RecursionError:
                return fail("the input is nested too deeply to read")
    finally:
        if main_thread and old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
    return rv if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
