"""The limiting functions: S_in (12), S_out (13), W (14)/(17), N_perp (20) and SGN (21).

The printed (12) and (13) take the value 1 - epsilon at R* and rise towards the side they
are meant to die on; the text (and the Appendix) want S_in(R*) = S_out(R*) = epsilon, S_in
largest near the centre and S_out largest far away (erratum E3). swarmband uses the
complements, so that both read as the text says; multiplied by the *outward* direction of (8)
they give exactly the printed field multiplied by the inward gradient of (2).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from swarmband.fields._types import ArrayLike, FloatArray
from swarmband.fields.ops import const, exp, select, sigmoid, tanh

# --- the terms (written once: NumPy evaluates them, the kernels lift them; see fields.ops) ---


def inner_limit(r: Any, alpha_in: Any, r_in: Any) -> Any:
    """S_in of (12), corrected: ``1 / (1 + exp(alpha_in (r - R_in)))``, ``R_in = R* - dR_in``.

    ``r`` ``[...]``; ``alpha_in``, ``r_in`` scalars or ``[...]``. Returns ``[...]`` in (0, 1).
    """
    return sigmoid(-alpha_in * (r - r_in))


def outer_limit(r: Any, alpha_out: Any, r_out: Any) -> Any:
    """S_out of (13), corrected: ``1 / (1 + exp(-alpha_out (r - R_out)))``,
    ``R_out = R* + dR_out``.

    ``r`` ``[...]``; ``alpha_out``, ``r_out`` scalars or ``[...]``. Returns ``[...]`` in (0, 1).
    """
    return sigmoid(alpha_out * (r - r_out))


def band_weight(r: Any, alpha_in: Any, r_in: Any, alpha_out: Any, r_out: Any) -> Any:
    """W of (14), (17): ``S_in(r) - S_out(r)``, the weight of the outward normal.

    ``r`` ``[...]``, the rest scalars or ``[...]``. Returns ``[...]`` in (-1, 1).
    """
    return inner_limit(r, alpha_in, r_in) - outer_limit(r, alpha_out, r_out)


def perp_weight(r: Any, R_star: Any, alpha_perp_in: Any, alpha_perp_out: Any) -> Any:
    """N_perp of (20), per side: ``exp(-alpha_perp (r - R*)^2)``, alpha_perp_in for r < R*.

    ``r`` ``[...]``, the rest scalars or ``[...]``. Returns ``[...]`` in [0, 1]; far from the
    band ``alpha_perp (r - R*)^2`` overflows to inf (NumPy: call under
    ``np.errstate(over="ignore")``) and the weight is 0.
    """
    dr = r - R_star
    return exp(-select(dr < const(0.0, dr), alpha_perp_in, alpha_perp_out) * dr * dr)


def side_sign(y_rot: Any, alpha_perp: Any) -> Any:
    """SGN of (21): ``-tanh(alpha_perp y_rot / 2) = 1 - 2 / (1 + exp(-alpha_perp y_rot))``.

    ``y_rot`` ``[...]`` formation-frame y; ``alpha_perp`` scalar or ``[...]``. Returns ``[...]``
    in (-1, 1).
    """
    z = alpha_perp * y_rot
    return -tanh(const(0.5, z) * z)


# --- the public functions (inputs converted, then the terms) ---


def s_in(r: ArrayLike, alpha_in: ArrayLike, R_star: ArrayLike, dR_in: ArrayLike) -> FloatArray:
    """S_in of (12), corrected: ``1 / (1 + exp(alpha_in (r - (R* - dR_in))))``.

    Close to 1 near the centre, 1/2 at R_in, epsilon at R* with alpha_in from (18).

    Args:
        r: elliptic distances, ``[...]``.
        alpha_in, R_star, dR_in: scalars or ``[...]``.

    Returns:
        ``[...]`` weights in (0, 1).
    """
    r_in = np.asarray(R_star, dtype=np.float64) - np.asarray(dR_in, dtype=np.float64)
    out = inner_limit(np.asarray(r, dtype=np.float64), np.asarray(alpha_in, dtype=np.float64), r_in)
    return np.asarray(out, dtype=np.float64)


def s_out(r: ArrayLike, alpha_out: ArrayLike, R_star: ArrayLike, dR_out: ArrayLike) -> FloatArray:
    """S_out of (13), corrected: ``1 / (1 + exp(-alpha_out (r - (R* + dR_out))))``.

    Close to 1 far from the centre, 1/2 at R_out, epsilon at R* with alpha_out from (19).

    Args:
        r: elliptic distances, ``[...]``.
        alpha_out, R_star, dR_out: scalars or ``[...]``.

    Returns:
        ``[...]`` weights in (0, 1).
    """
    r_out = np.asarray(R_star, dtype=np.float64) + np.asarray(dR_out, dtype=np.float64)
    out = outer_limit(
        np.asarray(r, dtype=np.float64), np.asarray(alpha_out, dtype=np.float64), r_out
    )
    return np.asarray(out, dtype=np.float64)


def weight(
    r: ArrayLike,
    alpha_in: ArrayLike,
    alpha_out: ArrayLike,
    R_star: ArrayLike,
    dR_in: ArrayLike,
    dR_out: ArrayLike,
) -> FloatArray:
    """W of (14), (17): ``S_in(r) - S_out(r)``, the weight of the outward direction.

    Strictly decreasing in r with W(R*) = 0 for any dR_in, dR_out, so it is positive (push
    out) strictly inside the R* ellipse and negative (pull in) strictly outside it: the
    Appendix's claim, without its sign slips (erratum E3).

    Returns:
        ``[...]`` weights in (-1, 1).
    """
    R = np.asarray(R_star, dtype=np.float64)
    out = band_weight(
        np.asarray(r, dtype=np.float64),
        np.asarray(alpha_in, dtype=np.float64),
        R - np.asarray(dR_in, dtype=np.float64),
        np.asarray(alpha_out, dtype=np.float64),
        R + np.asarray(dR_out, dtype=np.float64),
    )
    return np.asarray(out, dtype=np.float64)


def n_perp(
    r: ArrayLike, R_star: ArrayLike, alpha_perp_in: ArrayLike, alpha_perp_out: ArrayLike
) -> FloatArray:
    """N_perp of (20), ``exp(-alpha_perp (r - R*)^2)``, generalised to dR_in != dR_out.

    The inner side (r < R*) uses alpha_perp_in and the outer side alpha_perp_out, each from
    (22) with its own dR, so N_perp(R_in) = N_perp(R_out) = epsilon; the two halves meet at
    R* with value 1 and zero slope (erratum E5).

    Returns:
        ``[...]`` weights in [0, 1].
    """
    with np.errstate(over="ignore"):  # far from the band a * dr^2 -> inf, and exp(-inf) = 0
        out = perp_weight(
            np.asarray(r, dtype=np.float64),
            np.asarray(R_star, dtype=np.float64),
            np.asarray(alpha_perp_in, dtype=np.float64),
            np.asarray(alpha_perp_out, dtype=np.float64),
        )
    return np.asarray(out, dtype=np.float64)


def sgn(y_rot: ArrayLike, alpha_perp: ArrayLike) -> FloatArray:
    """SGN of (21): ``1 - 2 / (1 + exp(-alpha_perp y_rot)) = -tanh(alpha_perp y_rot / 2)``.

    Positive below the formation's x-axis and negative above it, so that with the tangent
    of :func:`swarmband.fields.frame.tangent` both halves flow to the front point.

    Args:
        y_rot: formation-frame y coordinates, ``[...]``.
        alpha_perp: slope, scalar or ``[...]``.

    Returns:
        ``[...]`` values in (-1, 1).
    """
    out = side_sign(np.asarray(y_rot, dtype=np.float64), np.asarray(alpha_perp, dtype=np.float64))
    return np.asarray(out, dtype=np.float64)
