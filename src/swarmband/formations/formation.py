"""The formation: its parameters, their validation and what follows from them."""

from __future__ import annotations

import math
import numbers
from typing import Any, Literal, get_args

import numpy as np
from pydantic import BaseModel, ConfigDict, field_validator, model_validator

from swarmband.errors import InvalidInput
from swarmband.fields import (
    FieldParams,
    alpha_avoid,
    alpha_in,
    alpha_out,
    alpha_perp,
    ellipse_perimeter,
    elliptic_distance,
    to_formation_frame,
)
from swarmband.fields._types import ArrayLike, FloatArray

Shape = Literal["ellipse", "circle", "arc", "line", "leader_follower_line"]
#: The readings of S_avoid (25) (docs/errata.md E6, E18; docs/reproduction.md compares them).
AvoidReading = Literal["distance", "sqrt", "uncentred"]
SHAPES: tuple[str, ...] = get_args(Shape)

# Allowed range of each scalar parameter, as (test, text for the error message).
# Lengths below 1e-9 m would overflow (22)'s 1 / dR^2; epsilon below 1e-15 overflows (18).
# Above, lengths (and centre coordinates) stop at 1e9 m: far beyond any swarm (a UTM
# northing is 1e7 m), and far enough from float64's end that the squares and sums of the
# derived parameters ((22), (29)) and the fields stay finite.
MIN_LENGTH = 1e-9
MAX_LENGTH = 1e9
MAX_KAPPA = 1e6
_LENGTH = (lambda v: MIN_LENGTH <= v <= MAX_LENGTH, "> 0 and <= 1e9 (metres, at least 1e-9)")
_RANGES: dict[str, tuple[Any, str]] = {
    "R_star": _LENGTH,
    "gamma": (lambda v: 1e-6 <= v <= 1e6, "> 0 and <= 1e6 (B / A, at least 1e-6)"),
    "dR_in": _LENGTH,
    "dR_out": _LENGTH,
    "dR_avoid": _LENGTH,
    "kappa": (lambda v: 0.0 < v <= MAX_KAPPA, "> 0 and <= 1e6"),
    "epsilon": (lambda v: 1e-15 <= v < 0.5, "in (0, 0.5), at least 1e-15"),
    "heading": (lambda v: True, "any finite angle (radians)"),
}
#: The scalar parameters that shape a formation (Table I): what a scenario's stages, events
#: and surfaces may set.
PARAMETERS: tuple[str, ...] = ("R_star", "gamma", "dR_in", "dR_out", "dR_avoid", "kappa", "epsilon")
_NUMBERS = (*PARAMETERS, "heading")


def robot_count(n_robots: Any, name: str = "n_robots") -> int:
    """``n_robots`` as an int: an integer >= 1 (NumPy's too; no bool, no float).

    Raises:
        InvalidInput: anything else, naming ``name``, what it got and what is allowed.
    """
    if isinstance(n_robots, bool | np.bool_) or not isinstance(n_robots, numbers.Integral):
        raise InvalidInput(f"{name} must be an integer >= 1 (robots), got {n_robots!r}")
    if n_robots < 1:
        raise InvalidInput(f"{name} = {n_robots} is not allowed: must be >= 1 (robots)")
    return int(n_robots)


def band_edges(R_star: float, dR_in: float, dR_out: float) -> tuple[float, float]:
    """``(R_in, R_out)``, the band's inner and outer edges (6), (7): R* - dR_in and
    R* + dR_out, in metres."""
    return R_star - dR_in, R_star + dR_out


class Formation(BaseModel):
    """Parameters of one elliptical formation (Table I), immutable and validated.

    The R* ellipse has semi-axes ``A = R_star`` along the formation's x-axis, which points
    along ``heading`` (radians, world frame), and ``B = gamma * R_star`` along its y-axis,
    around ``center`` (world metres). Robots are held in the band ``R_in <= r <= R_out`` and
    repel each other with half strength at ``dR_avoid``.

    Raises:
        pydantic.ValidationError (a ValueError): a parameter out of range, naming it, its
            value and the allowed range.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    shape: Shape = "ellipse"
    R_star: float
    gamma: float = 1.0
    dR_in: float
    dR_out: float
    dR_avoid: float
    kappa: float = 1.0
    epsilon: float = 1e-3
    center: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    # How (25) is read (E6, E18): "distance" (swarmband's), "sqrt" (the printed square root
    # of r_avoid, sign corrected), "uncentred" ((27) solved as printed: S_avoid(dR_avoid) = eps).
    avoid: AvoidReading = "distance"

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            unknown = sorted(set(data) - set(cls.model_fields))
            if unknown:
                allowed = ", ".join(cls.model_fields)
                key = unknown[0]
                raise ValueError(
                    f"{key} = {data[key]!r} is not a formation parameter; allowed: {allowed}"
                )
            # pydantic would read True as 1.0 and "2" as 2.0: neither is a number here.
            for key in _NUMBERS:
                if isinstance(data.get(key), bool | str | bytes):
                    raise ValueError(f"{key} = {data[key]!r} is not allowed: must be a number")
            c = data.get("center")
            if isinstance(c, str | bytes) or (
                isinstance(c, tuple | list) and any(isinstance(x, bool | str | bytes) for x in c)
            ):
                raise ValueError(f"center = {c!r} is not allowed: must be two numbers (metres)")
        return data

    @staticmethod
    def check_parameter(name: str, value: float) -> None:
        """Raise ValueError naming the parameter, its value and the allowed range."""
        ok, allowed = _RANGES[name]
        if not math.isfinite(value) or not ok(value):
            raise ValueError(f"{name} = {value!r} is not allowed: must be {allowed}")

    @field_validator(*_NUMBERS)
    @classmethod
    def _in_range(cls, v: float, info: Any) -> float:
        cls.check_parameter(info.field_name, v)
        return v

    @field_validator("center")
    @classmethod
    def _finite_center(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not all(math.isfinite(c) and abs(c) <= MAX_LENGTH for c in v):
            raise ValueError(
                f"center = {list(v)!r} is not allowed: must be two finite numbers "
                "(metres, at most 1e9 in size)"
            )
        return v

    @model_validator(mode="after")
    def _consistent(self) -> Formation:
        if self.dR_in >= self.R_star:
            raise ValueError(
                f"dR_in = {self.dR_in!r} is not allowed: must be < R_star = {self.R_star!r} "
                "(R_in = R_star - dR_in must stay positive)"
            )
        if self.kappa <= 2.0 * self.epsilon:
            raise ValueError(
                f"kappa = {self.kappa!r} is not allowed: "
                f"must be > 2 * epsilon = {2 * self.epsilon!r} "
                "(else alpha_avoid of (27) is not positive)"
            )
        if self.shape == "circle" and self.gamma != 1.0:
            raise ValueError(f"gamma = {self.gamma!r} is not allowed for a circle: must be 1")
        return self

    # --- derived parameters -------------------------------------------------------------

    @property
    def R_in(self) -> float:
        """Inner edge of the band, (6)."""
        return band_edges(self.R_star, self.dR_in, self.dR_out)[0]

    @property
    def R_out(self) -> float:
        """Outer edge of the band, (7)."""
        return band_edges(self.R_star, self.dR_in, self.dR_out)[1]

    @property
    def alpha_in(self) -> float:
        """(18)."""
        return alpha_in(self.dR_in, self.epsilon)

    @property
    def alpha_out(self) -> float:
        """(19)."""
        return alpha_out(self.dR_out, self.epsilon)

    @property
    def alpha_perp_in(self) -> float:
        """(22) for the inner side of the band."""
        return alpha_perp(self.dR_in, self.epsilon)

    @property
    def alpha_perp_out(self) -> float:
        """(22) for the outer side of the band (also the slope of SGN (21))."""
        return alpha_perp(self.dR_out, self.epsilon)

    @property
    def alpha_avoid(self) -> float:
        """(27)."""
        return alpha_avoid(self.dR_avoid, self.kappa, self.epsilon)

    @property
    def semi_axes(self) -> tuple[float, float]:
        """(A, B) = (R*, gamma R*) in metres."""
        return self.R_star, self.gamma * self.R_star

    @property
    def perimeter(self) -> float:
        """Perimeter of the R* ellipse, the corrected (29)."""
        return ellipse_perimeter(*self.semi_axes)

    @property
    def is_line(self) -> bool:
        """Whether the line field (30) replaces (23)."""
        return self.shape == "line"

    def dR_avoid_max(self, n_robots: int) -> float:
        """The corrected bound (29): perimeter / N, for N >= 1 robots (one robot alone
        has the whole perimeter).

        Raises:
            InvalidInput: ``n_robots`` is not an integer >= 1 (NumPy's integers count; a
                bool or a float such as 2.5 does not).
        """
        return self.perimeter / robot_count(n_robots)

    def field_params(self) -> FieldParams:
        """The plain constants the layer-0 field functions take."""
        return FieldParams(
            R_star=self.R_star,
            gamma=self.gamma,
            dR_in=self.dR_in,
            dR_out=self.dR_out,
            alpha_in=self.alpha_in,
            alpha_out=self.alpha_out,
            alpha_perp_in=self.alpha_perp_in,
            alpha_perp_out=self.alpha_perp_out,
            # The uncentred reading: the logistic of (25) centred at 0, (27)'s slope kept.
            dR_avoid=0.0 if self.avoid == "uncentred" else self.dR_avoid,
            alpha_avoid=self.alpha_avoid,
            kappa=self.kappa,
        )

    def replace(self, **changes: Any) -> Formation:
        """A validated copy with some parameters changed."""
        return Formation.model_validate({**self.model_dump(), **changes})

    # --- geometry -----------------------------------------------------------------------

    def to_frame(self, p: ArrayLike) -> FloatArray:
        """World positions ``[n, 2]`` -> formation-frame positions ``[n, 2]`` (corrected (3))."""
        return to_formation_frame(p, self.center, self.heading)

    def r(self, p: ArrayLike) -> FloatArray:
        """Elliptic distance (16) of world positions ``[n, 2]`` -> ``[n]``."""
        return elliptic_distance(self.to_frame(p), self.gamma)

    def in_band(self, p: ArrayLike) -> np.ndarray[Any, np.dtype[np.bool_]]:
        """Whether each world position ``[n, 2]`` lies in the band ``R_in <= r <= R_out`` (11)."""
        r = self.r(p)
        return (r >= self.R_in) & (r <= self.R_out)

    def derived(self, n_robots: int | None = None) -> dict[str, float]:
        """The derived parameters by name (what ``swarmband params`` prints)."""
        out = {
            "R_in": self.R_in,
            "R_out": self.R_out,
            "alpha_in": self.alpha_in,
            "alpha_out": self.alpha_out,
            "alpha_perp": self.alpha_perp_out,
            "alpha_perp_in": self.alpha_perp_in,
            "alpha_perp_out": self.alpha_perp_out,
            "alpha_avoid": self.alpha_avoid,
            "semi_axis_A": self.semi_axes[0],
            "semi_axis_B": self.semi_axes[1],
            "perimeter": self.perimeter,
        }
        if n_robots is not None:
            out["dR_avoid_max"] = self.dR_avoid_max(n_robots)
        return out
