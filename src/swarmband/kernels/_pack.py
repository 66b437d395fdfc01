"""Formation and vehicle parameters packed into flat arrays for the compiled kernels.

A packed formation is one float array of :data:`N_PARAMS` entries (or ``[N_PARAMS, B]`` for
B swarms, one column each) holding the inputs of (23), (28), (30) and what the kernels derive
from them once instead of once per robot: cos and sin of the heading, 1 / gamma, 1 / gamma^2,
R_in, R_out, the product flow * perp, and the squared cut radius of the repulsion (the sensing
radius, or the distance beyond which S_avoid is negligible if that is shorter).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields import FieldParams, Flow, flow_sign
from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.kernels._fastmath import tiny_for


class FormationLike(Protocol):
    """What the kernels read of a formation (``swarmband.formations.Formation`` is one): the
    kernels import nothing of the layers above ``fields``."""

    @property
    def center(self) -> tuple[float, float]: ...

    @property
    def heading(self) -> float: ...

    @property
    def is_line(self) -> bool: ...

    def field_params(self) -> FieldParams: ...


class VehicleLike(Protocol):
    """What the kernels read of a vehicle's parameters (``swarmband.dynamics``'
    ``HolonomicParams`` and ``UnicycleParams`` are such): the model's name ``KIND``, the
    speed below which the heading is kept, and the gains and limits by name (``gain``,
    ``max_speed``; a unicycle's ``max_turn_rate``, ``k_heading``, ``max_accel``)."""

    @property
    def KIND(self) -> str: ...

    @property
    def STOP_SPEED(self) -> float: ...

# Row indices of a packed formation.
CX, CY, COS, SIN = 0, 1, 2, 3
R_STAR, INV_G, INV_G2, R_IN, R_OUT = 4, 5, 6, 7, 8
A_IN, A_OUT, AP_IN, AP_OUT = 9, 10, 11, 12
DR_AVOID, A_AVOID, KAPPA = 13, 14, 15
RADIUS, FLOW_PERP, LINE = 16, 17, 18
CUT2_LO, CUT2_HI = 19, 20
HEADING = 21
FORM_W = 22  # weight of the formation terms: 1, or 0 for the repulsion alone
N_PARAMS = 23

# Vehicle parameters: holonomic uses the first two and the stop speed; the Ackermann UGV
# (the batched environments' kernel only) the last five too.
V_GAIN, V_MAX_SPEED, V_MAX_TURN, V_K_HEADING, V_MAX_ACCEL, V_STOP = 0, 1, 2, 3, 4, 5
V_WHEELBASE, V_MAX_STEER, V_K_SPEED, V_V_MIN, V_MAX_REVERSE = 6, 7, 8, 9, 10
N_VEHICLE = 11

MODEL_HOLONOMIC, MODEL_UNICYCLE, MODEL_ACKERMANN = 0, 1, 2
MODELS = {"holonomic": MODEL_HOLONOMIC, "unicycle": MODEL_UNICYCLE}  # by a params' ``KIND``
CAR_MODELS = {**MODELS, "ackermann": MODEL_ACKERMANN}

# The squared distance of two robots is exact to a few ulp; within this relative band around
# the sensing radius the kernels decide ``hypot(dx, dy) <= radius`` exactly, as the reference.
BAND64 = 16 * 2.0**-53
_BAND = {np.dtype(np.float64): BAND64, np.dtype(np.float32): 16 * 2.0**-24}


def _as_dtype(dtype: Any) -> np.dtype[Any]:
    d: np.dtype[Any] = np.dtype(dtype)
    if d not in _BAND:
        raise InvalidInput(f"dtype = {dtype!r} is not allowed: must be float64 or float32")
    return d


def pack_field_params(
    fp: FieldParams,
    center: ArrayLike = (0.0, 0.0),
    heading: ArrayLike = 0.0,
    *,
    sensing_radius: ArrayLike = math.inf,
    perp: ArrayLike = 1.0,
    flow: ArrayLike = 1.0,
    line: ArrayLike = False,
    formation_weight: ArrayLike = 1.0,
    dtype: Any = np.float64,
) -> npt.NDArray[Any]:
    """Pack field constants (scalars, or ``[B]`` arrays for B swarms) into ``[N_PARAMS(, B)]``.

    Args:
        fp: the constants of :class:`swarmband.fields.FieldParams`, each a scalar or ``[B]``.
        center: ``[2]`` or ``[B, 2]``; heading: scalar or ``[B]`` (radians).
        sensing_radius: metres (``inf``: every member is sensed).
        perp: multiplier of the N_perp term (1 on, 0 off); flow: +1 front, -1 back.
        line: use the line field (30) instead of (23).
        formation_weight: 1 (the field (28)), or 0 for the repulsion alone (the engine adds
            per-robot formation terms of its own).
        dtype: float64 or float32, the precision of the kernel it feeds.

    Returns:
        ``[N_PARAMS]`` if every input is a scalar, else ``[N_PARAMS, B]``.
    """
    dt = _as_dtype(dtype)
    cen = np.asarray(center, dtype=np.float64)
    cols = {
        **fp._asdict(), "heading": heading, "sensing_radius": sensing_radius, "perp": perp,
        "flow": flow, "line": line, "cx": cen[..., 0], "cy": cen[..., 1],
        "formation_weight": formation_weight,
    }
    arr = {k: np.asarray(v, dtype=np.float64) for k, v in cols.items()}
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arr.values()))
    except ValueError as e:
        raise InvalidInput(f"per-swarm parameters do not share one length: {e}") from None
    if len(shape) > 1:
        raise InvalidInput(f"per-swarm parameters must be scalars or [B] arrays, got {shape}")
    a = {k: np.broadcast_to(v, shape) for k, v in arr.items()}
    g = a["gamma"]
    out = np.empty((N_PARAMS, *shape), dtype=np.float64)
    out[CX], out[CY] = a["cx"], a["cy"]
    out[COS], out[SIN] = np.cos(a["heading"]), np.sin(a["heading"])
    out[HEADING] = a["heading"]
    out[R_STAR] = a["R_star"]
    out[INV_G] = 1.0 / g
    out[INV_G2] = 1.0 / (g * g)
    out[R_IN] = a["R_star"] - a["dR_in"]
    out[R_OUT] = a["R_star"] + a["dR_out"]
    out[A_IN], out[A_OUT] = a["alpha_in"], a["alpha_out"]
    out[AP_IN], out[AP_OUT] = a["alpha_perp_in"], a["alpha_perp_out"]
    out[DR_AVOID], out[A_AVOID], out[KAPPA] = a["dR_avoid"], a["alpha_avoid"], a["kappa"]
    out[RADIUS] = a["sensing_radius"]
    out[FLOW_PERP] = a["flow"] * a["perp"]
    out[LINE] = (a["line"] != 0).astype(np.float64)
    out[FORM_W] = a["formation_weight"]
    _set_cut(out, dt)
    return out.astype(dt)


def _set_cut(out: FloatArray, dt: np.dtype[Any]) -> None:
    """Rows CUT2_LO, CUT2_HI: a pair with d^2 <= CUT2_LO interacts, one with d^2 > CUT2_HI
    does not, and between them ``hypot(dx, dy) <= radius`` decides (exactly the rule of
    :func:`swarmband.control.sense`).

    S_avoid(r) < kappa exp(-alpha (r - dR_avoid)), so beyond
    ``r_cut = dR_avoid + ln(kappa / tiny) / alpha`` a term is below ``tiny`` (1e-17 in
    float64) and is skipped; where r_cut is inside the sensing radius no exact test is needed.
    """
    radius = out[RADIUS]
    if np.any(~(radius >= 0.0)):
        raise InvalidInput("sensing_radius must be >= 0 (metres; inf for all)")
    tiny = tiny_for(dt)
    with np.errstate(divide="ignore", invalid="ignore"):
        r_cut = out[DR_AVOID] + np.log(out[KAPPA] / tiny) / out[A_AVOID]
    band = _BAND[dt]
    exact = radius <= r_cut
    r2 = radius * radius
    out[CUT2_LO] = np.where(exact, r2 * (1.0 - band), r_cut * r_cut)
    out[CUT2_HI] = np.where(exact, r2 * (1.0 + band), r_cut * r_cut)
    if dt == np.float32:
        # Kept below float32's largest value so that the float32 copy stays ordered.
        big = float(np.finfo(np.float32).max)
        out[CUT2_LO] = np.minimum(out[CUT2_LO], big)
        out[CUT2_HI] = np.where(np.isinf(out[CUT2_HI]), np.inf, np.minimum(out[CUT2_HI], big))


def pack_formation(
    formation: FormationLike,
    *,
    sensing_radius: float = math.inf,
    perp: bool | float = True,
    flow: Flow = "front",
    dtype: Any = np.float64,
) -> npt.NDArray[Any]:
    """One formation (with its centre and heading) as the ``[N_PARAMS]`` array the kernels take.

    Args:
        formation: the formation; its shape decides (23) or the line field (30).
        sensing_radius: metres; neighbours farther away are not sensed.
        perp: whether the N_perp band flow is on; flow: "front" or "back".
        dtype: float64 or float32.
    """
    return pack_field_params(
        formation.field_params(), formation.center, formation.heading,
        sensing_radius=sensing_radius, perp=float(perp), flow=flow_sign(flow),
        line=formation.is_line, dtype=dtype,
    )  # fmt: skip


def pack_formations(
    formations: Sequence[FormationLike],
    *,
    sensing_radius: ArrayLike = math.inf,
    perp: ArrayLike = 1.0,
    flow: Flow = "front",
    dtype: Any = np.float64,
) -> npt.NDArray[Any]:
    """B formations as ``[N_PARAMS, B]``, one column per swarm (for the batched kernels)."""
    if not formations:
        raise InvalidInput("formations must hold at least one formation")
    fps = [f.field_params() for f in formations]
    fields = {k: np.array([getattr(p, k) for p in fps], dtype=np.float64)
              for k in FieldParams._fields}
    return pack_field_params(
        FieldParams(**fields),
        np.array([f.center for f in formations], dtype=np.float64),
        np.array([f.heading for f in formations], dtype=np.float64),
        sensing_radius=sensing_radius, perp=perp, flow=flow_sign(flow),
        line=np.array([f.is_line for f in formations]), dtype=dtype,
    )


def set_pose(packed: npt.NDArray[Any], center: ArrayLike, heading: ArrayLike | None) -> None:
    """Move a packed formation (``[N_PARAMS]`` or ``[N_PARAMS, B]``) in place.

    Args:
        packed: the array to update.
        center: ``[2]`` (or ``[B, 2]``) the new centre.
        heading: scalar (or ``[B]``) the new heading in radians; None keeps it.
    """
    cen = np.asarray(center, dtype=np.float64)
    packed[CX] = cen[..., 0]
    packed[CY] = cen[..., 1]
    if heading is not None:
        h = np.asarray(heading, dtype=np.float64)
        packed[HEADING] = h
        packed[COS] = np.cos(h)
        packed[SIN] = np.sin(h)


def pack_vehicle(
    params: VehicleLike | None = None, dtype: Any = np.float64, cars: bool = False
) -> tuple[int, npt.NDArray[Any]]:
    """``(model code, [N_VEHICLE] array)`` of a holonomic or unicycle parameter set (None:
    a holonomic robot with gain 1, max_speed 2); with ``cars``, an Ackermann one too.

    Per-robot (array-valued) parameters are not supported by the fast kernels.

    Raises:
        ValueError: another model, or per-robot values.
    """
    models = CAR_MODELS if cars else MODELS
    kind = "holonomic" if params is None else str(getattr(params, "KIND", ""))
    if kind not in models:
        raise InvalidInput(
            f"the fast kernels support {', '.join(models)} robots, not {params!r}"
        )
    out = np.array([1.0, 2.0, 2.0, 2.0, math.inf, 1e-6, 1.0, 0.5, 1.0, 0.5, 0.0],
                   dtype=np.float64)  # fmt: skip
    names = ("gain", "max_speed", "max_turn_rate", "k_heading", "max_accel", "STOP_SPEED",
             "wheelbase", "max_steer", "k_speed", "v_min", "max_reverse")  # fmt: skip
    for k, name in enumerate(names):
        if params is not None and hasattr(params, name):
            value = getattr(params, name)
            if isinstance(value, np.ndarray):
                raise InvalidInput(
                    f"{type(params).__name__}.{name} holds per-robot values; the fast kernels "
                    "take one value for the whole swarm"
                )
            out[k] = float(value)
    return models[kind], out.astype(_as_dtype(dtype))
