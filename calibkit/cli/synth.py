"""``calibkit synth``: the ground-truth generators, each subcommand imported on first use."""

from __future__ import annotations

import importlib

import click

#: name → (module, attribute, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str, str]] = {
    "intrinsics": (
        "calibkit.cli.intrinsics",
        "synth_intrinsics",
        "Rendered board images through a known camera.",
    ),
    "handeye": (
        "calibkit.cli.handeye",
        "synth_handeye",
        "Hand-eye stations with known T_ee_cam / T_base_cam.",
    ),
    "scene": (
        "calibkit.cli.localize",
        "synth_scene",
        "RGB-D frames of occluded fruit; vibrating streams with an IMU.",
    ),
}


class _LazySynth(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(SUBCOMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in SUBCOMMANDS:
            return None
        module, attr, _ = SUBCOMMANDS[cmd_name]
        cmd = getattr(importlib.import_module(module), attr)
        assert isinstance(cmd, click.Command)
        return cmd

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        with formatter.section("Commands"):
            formatter.write_dl([(n, SUBCOMMANDS[n][2]) for n in sorted(SUBCOMMANDS)])


@click.group(
    cls=_LazySynth,
    epilog="\b\nExamples:\n  calibkit synth intrinsics --out data/synth_cam --preset hard\n"
    "  calibkit synth handeye --setup eye-in-hand --out data/he\n"
    "  calibkit synth scene --out data/scene --eye-in-hand\n"
    "  calibkit synth scene --out data/vib --vibration severe --points-only",
)
def synth() -> None:
    """Synthetic data with known ground truth."""
