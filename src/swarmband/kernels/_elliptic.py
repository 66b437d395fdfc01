"""The ellipse's arc length compiled: :func:`swarmband.fields.perimeter.ellipse_arc_length`.

The reference evaluates SciPy's incomplete elliptic integral of the second kind,
``E(phi | m)`` (``scipy.special.ellipeinc``), which Numba cannot call. Here it is Carlson's
symmetric form (DLMF 19.25.9), ``E(phi | m) = s R_F(c^2, 1 - m s^2, 1) - (m / 3) s^3
R_D(c^2, 1 - m s^2, 1)`` with ``s, c = sin, cos phi`` for ``|phi| <= pi / 2``, extended by
``E(phi + k pi) = E(phi) + 2 k E(m)``; R_F and R_D by Carlson's duplication (DLMF 19.36.i)
until every argument is within :data:`RF_TOL` (:data:`RD_TOL`) of their mean, then his
fifth-order series: relative error below 1e-15, tested against SciPy.
"""

from __future__ import annotations

import math

from swarmband.kernels._jit import inline

#: Carlson's duplication stops where every argument is within this share of their mean:
#: the series' error is then below ``RF_TOL^6 / 4`` (``RD_TOL^6 / 4``).
RF_TOL = 1e-3
RD_TOL = 1e-3


@inline
def carlson_rf(x: float, y: float, z: float) -> float:
    """Carlson's ``R_F(x, y, z)`` (x, y, z >= 0, at most one of them 0)."""
    # (new names, never the arguments reassigned: Numba's inlining of a loop that
    # reassigns an argument can write the caller's variable of that name)
    fx, fy, fz = x, y, z
    while True:
        sx, sy, sz = math.sqrt(fx), math.sqrt(fy), math.sqrt(fz)
        lam = sx * (sy + sz) + sy * sz
        fx, fy, fz = 0.25 * (fx + lam), 0.25 * (fy + lam), 0.25 * (fz + lam)
        ave = (fx + fy + fz) / 3.0
        dx, dy, dz = (ave - fx) / ave, (ave - fy) / ave, (ave - fz) / ave
        if max(abs(dx), abs(dy), abs(dz)) <= RF_TOL:
            break
    e2 = dx * dy - dz * dz
    e3 = dx * dy * dz
    return (1.0 + (e2 / 24.0 - 0.1 - 3.0 / 44.0 * e3) * e2 + e3 / 14.0) / math.sqrt(ave)


@inline
def carlson_rd(x: float, y: float, z: float) -> float:
    """Carlson's ``R_D(x, y, z)`` (x, y >= 0 not both 0, z > 0)."""
    total = 0.0
    fac = 1.0
    gx, gy, gz = x, y, z
    while True:
        sx, sy, sz = math.sqrt(gx), math.sqrt(gy), math.sqrt(gz)
        lam = sx * (sy + sz) + sy * sz
        total += fac / (sz * (gz + lam))
        fac *= 0.25
        gx, gy, gz = 0.25 * (gx + lam), 0.25 * (gy + lam), 0.25 * (gz + lam)
        ave = 0.2 * (gx + gy + 3.0 * gz)
        dx, dy, dz = (ave - gx) / ave, (ave - gy) / ave, (ave - gz) / ave
        if max(abs(dx), abs(dy), abs(dz)) <= RD_TOL:
            break
    c1, c2, c3, c4 = 3.0 / 14.0, 1.0 / 6.0, 9.0 / 22.0, 3.0 / 26.0
    c5, c6 = 0.25 * c3, 1.5 * c4
    ea = dx * dy
    eb = dz * dz
    ec = ea - eb
    ed = ea - 6.0 * eb
    ee = ed + ec + ec
    series = 1.0 + ed * (-c1 + c5 * ed - c6 * dz * ee)
    series += dz * (c2 * ee + dz * (-c3 * ec + dz * c4 * ea))
    return 3.0 * total + fac * series / (ave * math.sqrt(ave))


@inline
def ellipe(m: float) -> float:
    """The complete integral ``E(m)``, ``0 <= m < 1``."""
    return carlson_rf(0.0, 1.0 - m, 1.0) - m / 3.0 * carlson_rd(0.0, 1.0 - m, 1.0)


@inline
def ellipeinc(phi: float, m: float) -> float:
    """The incomplete integral ``E(phi | m)`` for any real phi, ``0 <= m < 1`` (``phi`` itself
    for ``m = 0``, as SciPy's)."""
    if m == 0.0:
        return phi
    k = math.floor(phi / math.pi + 0.5)
    p = phi - k * math.pi
    s, co = math.sin(p), math.cos(p)
    q = 1.0 - m * s * s
    part = s * carlson_rf(co * co, q, 1.0) - m / 3.0 * s * s * s * carlson_rd(co * co, q, 1.0)
    return part + 2.0 * k * ellipe(m) if k != 0.0 else part


@inline
def arc_length(theta: float, a: float, b: float) -> float:
    """Arc length of the ellipse ``(a cos t, b sin t)`` from 0 to theta (metres), the branch
    of :func:`~swarmband.fields.perimeter.ellipse_arc_length`: ``b E(theta | m)`` for
    ``b >= a``, ``a [E(theta - pi/2 | m) + E(m)]`` otherwise, ``m = 1 - (min/max)^2``."""
    if b >= a:
        r = a / b
        return b * ellipeinc(theta, 1.0 - r * r)
    r = b / a
    m = 1.0 - r * r
    return a * (ellipeinc(theta - 0.5 * math.pi, m) + ellipe(m))

