"""``calibkit export``: a hand-eye result as robot-software snippets."""

from __future__ import annotations

from pathlib import Path

import click


@click.command(
    epilog="""\b
Examples:
  calibkit export handeye.yaml --to ros2-static
  calibkit export handeye.yaml --to urdf-joint --parent tool0 --child camera_color_optical_frame
  calibkit export handeye.yaml --to moveit -o camera_pose.launch   # as MoveIt Calibration saves it
  calibkit export handeye.yaml --to ros2-launch -o calib_tf.launch.py
"""
)
@click.argument("result", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--to",
    "fmt",
    required=True,
    type=click.Choice(["ros2-static", "ros2-launch", "urdf-joint", "moveit", "moveit-yaml"]),
)
@click.option(
    "--parent",
    help="Parent frame name (default: base for eye-to-hand, ee for eye-in-hand, as in the result).",
)
@click.option("--child", help="Child frame name (default: cam).")
@click.option(
    "--fixed",
    is_flag=True,
    help="Export the fixed transform (T_base_target / T_ee_target) instead of the camera.",
)
@click.option(
    "-o",
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write to a file instead of stdout.",
)
def export(
    result: Path, fmt: str, parent: str | None, child: str | None, fixed: bool, out: Path | None
) -> None:
    """Print (or write) the hand-eye transform of RESULT for ROS 2, a URDF or MoveIt,
    with its parent and child frames named explicitly."""

    from calibkit.exports import export_transform
    from calibkit.handeye import frame_names, read_handeye_file
    from calibkit.io import atomic_write
    from calibkit.paths import OutputPlan

    OutputPlan([result]).file(out)
    setup, T, entry = read_handeye_file(result, fixed=fixed)
    key = frame_names(setup)[1 if fixed else 0]
    p_default, c_default = key[2:].split("_", 1)
    text = export_transform(
        T,
        fmt,
        parent=parent or entry.get("parent_frame", p_default),
        child=child or entry.get("child_frame", c_default),
    )
    if out is None:
        click.echo(text, nl=False)
    else:
        with atomic_write(out) as fh:
            fh.write(text)
        click.echo(f"wrote {out}", err=True)
