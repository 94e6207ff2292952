"""``calibkit synth``: the ground-truth generators, each subcommand imported on first use."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import click

from calibkit.cli._options import force_option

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
    "guide": (
        "calibkit.cli.synth",
        "synth_guide",
        "Every file docs/guide.md reads, at its paths: a rehearsal of the guide.",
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
    "  calibkit synth scene --out data/vib --vibration severe --points-only\n"
    "  calibkit synth guide --out rehearsal",
)
def synth() -> None:
    """Synthetic data with known ground truth."""


@click.command(
    "guide",
    epilog="\b\nExample:\n  calibkit synth guide --out rehearsal && cd rehearsal\n"
    "  (then type the guide's commands as printed)",
)
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder to create: targets/, shots/cam, shots/he, joints.csv, my_arm.urdf, kin/, lt/, "
    "frames/, stream/, T_imu_cam.yaml, trial.csv, rs_intrinsics.txt, truth/.",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@force_option
@click.pass_obj
def synth_guide(obj: Any, out_dir: Path, seed: int, force: bool) -> None:
    """Write every file docs/guide.md's commands read, at the paths they name, from one
    synthetic rig (a UR5e with the camera on its flange, the guide's ChArUco board) whose
    truth is in truth/: run the guide's commands inside the folder as printed."""
    import numpy as np

    from calibkit.paths import atomic_dir
    from calibkit.synthetic.guide import make_guide_rehearsal

    with atomic_dir(out_dir, force=force) as tmp:
        obj.info(
            "rendering the rehearsal (1-2 min: 35 board images and 72 RGB-D frames at 1280x720)"
        )
        make_guide_rehearsal(tmp, np.random.default_rng(seed), provenance=obj.provenance())
    obj.summary(
        [
            f"wrote the guide's rehearsal to {out_dir} (truth in {Path(out_dir) / 'truth'}); "
            f"cd {out_dir} and run the guide's commands as printed"
        ]
    )
