"""Shared CLI machinery: commands that accept the flag names of earlier versions."""

from __future__ import annotations

from typing import Any

import click

__all__ = ["Choice", "Command", "Real", "force_option", "positive"]


class Command(click.Command):
    """A click command that also accepts ``legacy_flags`` (old name → new name): scripts
    written for an earlier calibkit keep working, ``--help`` shows only the new names."""

    def __init__(
        self, *args: Any, legacy_flags: dict[str, str] | None = None, **kwargs: Any
    ) -> None:
        super().__init__(*args, **kwargs)
        self.legacy_flags = dict(legacy_flags or {})

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        return super().parse_args(ctx, [self._rename(a) for a in args])

    def _rename(self, arg: str) -> str:
        name, eq, value = arg.partition("=")
        new = self.legacy_flags.get(name)
        return arg if new is None else f"{new}{eq}{value}"


class Choice(click.Choice):
    """A choice that also takes other spellings of its values (``aliases``: alias →
    value), converted to the value; ``--help`` lists the values only."""

    def __init__(
        self, choices: list[str], *, aliases: dict[str, str] | None = None, **kw: Any
    ) -> None:
        super().__init__(choices, **kw)
        self.aliases = dict(aliases or {})

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        return super().convert(self.aliases.get(value, value), param, ctx)


class Real(click.FloatRange):
    """A finite float (``nan`` and ``inf`` are refused), optionally within a range —
    click's FloatRange lets NaN through every bound."""

    name = "float"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        import math

        rv = click.FLOAT.convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return super().convert(rv, param, ctx)

    def _describe_range(self) -> str:
        if self.min is None and self.max is None:
            return "finite"
        return super()._describe_range()


def positive(**kw: Any) -> Real:
    """A finite float > 0."""
    return Real(min=0, min_open=True, **kw)


def force_option(f: Any) -> Any:
    """``--force``: write into an output folder that holds files calibkit did not write."""
    return click.option(
        "--force",
        is_flag=True,
        help="Write into an output folder that holds files calibkit did not write there "
        "(only the files this command writes are replaced; nothing is deleted).",
    )(f)


def estimator_options(f: Any) -> Any:
    """The depth estimators' published parameters (``weighted_centroid`` σ, κ and d̄;
    ``roi_median``'s shrink) as options."""
    for opt in reversed(
        [
            click.option("--sigma-frac", type=Real(min=0, min_open=True, max=5), default=0.25, show_default=True,
                         help="weighted_centroid: σ of the spatial weight, as a fraction of the box width."),
            click.option("--kappa-mm", type=Real(min=0, min_open=True, max=1000), default=25.0, show_default=True,
                         help="weighted_centroid: κ of the depth weight exp(−|d − d̄|/κ), mm."),
            click.option("--depth-reference", type=click.Choice(["mean", "median"]), default="mean", show_default=True,
                         help="weighted_centroid: d̄ is the mean of the box's valid depths (as published) or their median."),
            click.option("--roi-shrink", type=Real(min=0, min_open=True, max=1), default=0.5, show_default=True,
                         help="roi_median: the box shrunk to this fraction about its centre."),
        ]
    ):  # fmt: skip
        f = opt(f)
    return f


def box_filter_options(f: Any) -> Any:
    """Detection filters applied before localisation (dropped boxes become rejected rows)."""
    for opt in reversed(
        [
            click.option("--min-confidence", type=Real(min=0, max=1), default=0.0, show_default=True,
                         help="Drop boxes whose detector confidence is below this."),
            click.option("--min-area-px", type=Real(min=0), default=0.0, show_default=True,
                         help="Drop boxes smaller than this many pixels."),
            click.option("--max-depth-m", type=Real(min=0, min_open=True), default=None,
                         help="Drop objects located farther than this (camera z, m)."),
        ]
    ):  # fmt: skip
        f = opt(f)
    return f


def estimator_params(
    sigma_frac: float, kappa_mm: float, depth_reference: str, roi_shrink: float
) -> dict[str, Any]:
    """The options of :func:`estimator_options` as estimator keyword arguments."""
    return {
        "sigma_frac": sigma_frac,
        "kappa_m": kappa_mm / 1000,
        "depth_reference": depth_reference,
        "shrink": roi_shrink,
    }


def box_filter(min_confidence: float, min_area_px: float, max_depth_m: float | None) -> Any:
    """The options of :func:`box_filter_options` as a :class:`calibkit.localize.BoxFilter`."""
    from calibkit.localize import BoxFilter

    return BoxFilter(
        min_confidence, min_area_px, float("inf") if max_depth_m is None else max_depth_m
    )


def robot_frame_options(f: Any) -> Any:
    """``--base-frame`` / ``--tip-frame`` (aliases ``--base-link`` / ``--tip-link``, one
    name on every command): the chain of a URDF ``--robot``."""
    f = click.option(
        "--tip-frame",
        "--tip-link",
        "tip_frame",
        help="With a URDF: the flange link (default: tool0 / flange / ee_link, else the single "
        "leaf link). Alias --tip-link.",
    )(f)
    return click.option(
        "--base-frame",
        "--base-link",
        "base_frame",
        help="With a URDF: the base link (default: the URDF's root link). Alias --base-link.",
    )(f)


def robot_file(name: str | None) -> Any:
    """The file behind a ``--robot`` value (a table or URDF), None for a shipped name."""
    from pathlib import Path

    if not name:
        return None
    p = Path(name)
    return p if p.suffix.lower() in (".yaml", ".yml", ".csv", ".urdf") else None


def resolve_robot(name: str | None, base_frame: str | None, tip_frame: str | None) -> Any:
    """The robot of ``--robot`` (+ ``--base-frame`` / ``--tip-frame``), or None."""
    from calibkit.errors import InputError

    if not name:
        if base_frame or tip_frame:
            raise InputError("--base-frame and --tip-frame go with a URDF --robot")
        return None
    from calibkit.kinematics import load_robot

    return load_robot(name, base_frame=base_frame, tip_frame=tip_frame)
