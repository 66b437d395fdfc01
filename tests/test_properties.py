"""Hypothesis properties of the fields over random valid formations.

The invariants are those the paper and docs/errata.md state: W(R*) = 0 (Appendix), the field
pushes out inside the R* ellipse and pulls in outside it, the band R_in <= r <= R_out traps a lone
robot (11), everything is finite, the fields do not depend on where the world's origin and axes
are, and the repulsion (25)-(26) is symmetric and dies out with distance.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from swarmband.control import swarm_velocity
from swarmband.fields import (
    combined_field,
    formation_field,
    line_field,
    pairwise_avoidance,
    s_in,
    s_out,
    weight,
)
from swarmband.formations import Formation

pytestmark = pytest.mark.filterwarnings("error")

PROFILE = settings(max_examples=150, deadline=None,
                   suppress_health_check=[HealthCheck.too_slow])
# Up to 20000 Euler steps an example (about 0.2 s each): 40 examples (each shape, perp on and off).
SLOW_PROFILE = settings(max_examples=40, deadline=None,
                        suppress_health_check=[HealthCheck.too_slow])


@st.composite
def formations(draw, shapes=("ellipse", "circle", "arc"), min_frac=0.05, big_center=True):
    """Valid Formation parameters: dR_in < R*, kappa > 2 eps, eps in (0, 0.5)."""
    shape = draw(st.sampled_from(shapes))
    R = draw(st.floats(1.0, 1000.0))
    gamma = 1.0 if shape == "circle" else draw(st.floats(0.2, 2.0))
    dR_in = R * draw(st.floats(min_frac, 0.9))
    dR_out = R * draw(st.floats(min_frac, 2.0))
    dR_avoid = R * draw(st.floats(0.01, 2.0))
    eps = draw(st.floats(1e-9, 0.45))
    kappa = draw(st.floats(2.0 * eps, 10.0, exclude_min=True))
    lim = 1e6 if big_center else 1e4
    center = (draw(st.floats(-lim, lim)), draw(st.floats(-lim, lim)))
    heading = draw(st.floats(-10.0, 10.0))
    return Formation(shape=shape, R_star=R, gamma=gamma, dR_in=dR_in, dR_out=dR_out,
                     dR_avoid=dR_avoid, kappa=kappa, epsilon=eps, center=center,
                     heading=heading)


def rot(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def world_points(f: Formation, rho: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """World points at elliptic distance rho R* and parametric angle theta of the formation."""
    pf = np.stack([rho * f.R_star * np.cos(theta), rho * f.gamma * f.R_star * np.sin(theta)], -1)
    return np.asarray(f.center) + pf @ rot(f.heading).T


def frame_and_r(f: Formation, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Independent formation-frame coordinates R(-phi)(p - c) and elliptic distance (16)."""
    pf = (p - np.asarray(f.center)) @ rot(f.heading)
    return pf, np.sqrt(pf[:, 0] ** 2 + (pf[:, 1] / f.gamma) ** 2)


def world_normal(f: Formation, pf: np.ndarray) -> np.ndarray:
    """Independent outward normal grad r / |grad r| rotated into the world frame."""
    g = np.stack([pf[:, 0], pf[:, 1] / f.gamma**2], -1)
    g /= np.linalg.norm(g, axis=1)[:, None]
    return g @ rot(f.heading).T


angles = st.lists(st.floats(0.0, 2 * math.pi), min_size=1, max_size=12)


@PROFILE
@given(f=formations(min_frac=1e-3))
def test_weight_vanishes_on_R_star(f):
    """Appendix, (17)-(19): S_in(R*) = S_out(R*) = eps, so W(R*) = 0 to a tolerance of 1e-9 eps."""
    fp = f.field_params()
    eps = f.epsilon
    assert s_in(f.R_star, fp.alpha_in, f.R_star, f.dR_in) == pytest.approx(eps, rel=1e-9)
    assert s_out(f.R_star, fp.alpha_out, f.R_star, f.dR_out) == pytest.approx(eps, rel=1e-9)
    w = weight(f.R_star, fp.alpha_in, fp.alpha_out, f.R_star, f.dR_in, f.dR_out)
    assert abs(w) <= 1e-9 * eps


@PROFILE
@given(
    f=formations(),
    inside=st.lists(st.floats(1e-3, 1.0 - 2e-6), min_size=1, max_size=8),
    outside=st.lists(st.floats(1.0 + 2e-6, 10.0), min_size=1, max_size=8),
    theta=angles,
    perp=st.booleans(),
)
def test_field_points_out_inside_and_in_outside(f, inside, outside, theta, perp):
    """Appendix, (23): v . n > 0 strictly inside the R* ellipse, < 0 strictly outside it."""
    rho = np.array(inside + outside)
    th = np.resize(np.array(theta), rho.size)
    p = world_points(f, rho, th)
    pf, r = frame_and_r(f, p)
    keep = np.abs(r - f.R_star) > 1e-6 * f.R_star
    assume(keep.any())
    v = formation_field(p, f.center, f.heading, f.field_params(), perp=float(perp))
    out_n = np.sum(v * world_normal(f, pf), axis=1)
    radial = np.sum(v * (p - np.asarray(f.center)), axis=1)
    inner = keep & (r < f.R_star)
    outer = keep & (r > f.R_star)
    assert np.all(out_n[inner] > 0) and np.all(out_n[outer] < 0)
    if not perp:  # the tangent term has a radial part unless gamma = 1, so only with perp off
        assert np.all(radial[inner] > 0) and np.all(radial[outer] < 0)


# Coordinates of any magnitude up to 1e100 m (0 or at least 1e-100 m, so no two differ by a
# subnormal amount: that case is the xfail in test_fields.py).
coord = st.one_of(st.just(0.0), st.floats(1e-100, 1e100), st.floats(-1e100, -1e-100))
points = st.lists(st.tuples(coord, coord), min_size=1, max_size=6)


@PROFILE
@given(f=formations(shapes=("ellipse", "circle", "arc", "line")), p=points, q=points,
       perp=st.sampled_from([0.0, 1.0]), flow=st.sampled_from([-1.0, 1.0]))
def test_vectors_finite_for_any_finite_input(f, p, q, perp, flow):
    """(23), (28), (30): finite vectors, without warnings, for any positions up to 1e100 m."""
    fp = f.field_params()
    P, Q = np.array(p), np.array(q)
    outs = [
        formation_field(P, f.center, f.heading, fp, perp=perp, flow=flow),
        line_field(P, f.center, f.heading, fp),
        combined_field(P, f.center, f.heading, fp, Q, perp=perp, flow=flow),
        combined_field(P, f.center, f.heading, fp, Q, line=True),
    ]
    PQ = np.concatenate([P, Q])
    if np.all(np.abs(PQ) <= 1e9):  # the library's own range for a position
        outs.append(swarm_velocity(PQ, f, perp=bool(perp)))
    else:
        with pytest.raises(ValueError, match=r"at most 1e\+09 m"):
            swarm_velocity(PQ, f, perp=bool(perp))
    for v in outs:
        assert v.shape[1] == 2 and np.all(np.isfinite(v))


def lipschitz_bound(f: Formation, pf: np.ndarray, min_sep: float) -> float:
    """A generous bound on how fast the field changes with position (per metre)."""
    fp = f.field_params()
    g = min(f.gamma, 1.0)
    r_min = float(np.min(np.hypot(pf[:, 0], pf[:, 1])))
    return (fp.alpha_in + fp.alpha_out + fp.alpha_perp_in + fp.alpha_perp_out
            + math.sqrt(fp.alpha_perp_in + fp.alpha_perp_out) + 1.0 / (g * g * r_min)
            + f.kappa * (fp.alpha_avoid + 1.0 / min_sep) * pf.shape[0])


@PROFILE
@given(
    f=formations(shapes=("ellipse", "circle", "arc", "line"), big_center=False),
    rho=st.lists(st.floats(0.05, 4.0), min_size=2, max_size=6),
    theta=angles,
    angle=st.floats(-7.0, 7.0),
    shift=st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)),
    perp=st.booleans(),
    flow=st.sampled_from(["front", "back"]),
)
def test_rigid_motion_of_world_rotates_vectors(f, rho, theta, angle, shift, perp, flow):
    """(3): moving world, centre and heading rigidly by (R, t) turns every vector by R."""
    p = world_points(f, np.array(rho), np.resize(np.array(theta), len(rho)))
    d = p[:, None, :] - p[None, :, :]
    sep = np.hypot(d[..., 0], d[..., 1])[~np.eye(len(rho), dtype=bool)]
    assume(sep.min() > 1e-3 * f.R_star)
    R, t = rot(angle), np.array(shift)
    moved = f.replace(center=tuple(R @ np.asarray(f.center) + t), heading=f.heading + angle)
    v = swarm_velocity(p, f, perp=perp, flow=flow)
    v2 = swarm_velocity(p @ R.T + t, moved, perp=perp, flow=flow)
    pf, _ = frame_and_r(f, p)
    scale = float(np.max(np.abs(p))) + float(np.max(np.abs(t))) + float(np.max(np.abs(f.center)))
    tol = 1e-12 + 64 * np.finfo(float).eps * scale * lipschitz_bound(f, pf, float(sep.min()))
    np.testing.assert_allclose(v2, v @ R.T, atol=tol, rtol=0)


def integrate_lone_robots(f: Formation, p: np.ndarray, perp: float, max_steps: int = 20000):
    """Euler-integrate the single-robot field (23); stop 200 steps after all are in the band."""
    fp = f.field_params()
    k_max = max(1.0, 1.0 / f.gamma)  # |grad r| <= max(1, 1/gamma)
    d_min = min(f.dR_in, f.dR_out)
    settle = None
    for step in range(max_steps):
        _, r = frame_and_r(f, p)
        # explicit Euler with a per-robot step: small near the band, larger far from it
        dt = 0.05 * np.maximum(d_min, 0.25 * np.abs(r - f.R_star)) / k_max
        p = p + dt[:, None] * formation_field(p, f.center, f.heading, fp, perp=perp)
        if settle is None and step % 20 == 0:
            _, r = frame_and_r(f, p)
            if np.all((r >= f.R_in) & (r <= f.R_out)):
                settle = step
        if settle is not None and step >= settle + 200:
            break
    return p


@SLOW_PROFILE
@given(
    f=formations(min_frac=0.05),
    rho=st.lists(st.floats(1e-3, 4.0), min_size=1, max_size=10),
    theta=angles,
    perp=st.booleans(),
)
def test_lone_robot_flow_ends_in_band(f, rho, theta, perp):
    """(11), (23): a robot alone, from anywhere but the centre, ends in R_in <= r <= R_out."""
    p0 = world_points(f, np.array(rho), np.resize(np.array(theta), len(rho)))
    p = integrate_lone_robots(f, p0, float(perp))
    assert np.all(np.isfinite(p))
    _, r = frame_and_r(f, p)
    assert np.all(r >= f.R_in) and np.all(r <= f.R_out), (r, f.R_in, f.R_out)


@PROFILE
@given(
    f=formations(),
    a=st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
    direction=st.floats(0.0, 2 * math.pi),
    d1=st.floats(1e-6, 1e3),
    d2=st.floats(1e-6, 1e3),
)
def test_repulsion_symmetric_and_decreasing(f, a, direction, d1, d2):
    """(25)-(26) corrected: equal and opposite between two robots, weaker the farther apart."""
    fp = f.field_params()
    u = np.array([math.cos(direction), math.sin(direction)])
    pa = np.array([a])
    near, far = sorted([d1, d2])
    forces = []
    for d in (near, far):
        pb = pa + d * u
        f_ab = pairwise_avoidance(pa, pb, None, fp.alpha_avoid, fp.dR_avoid, fp.kappa)
        f_ba = pairwise_avoidance(pb, pa, None, fp.alpha_avoid, fp.dR_avoid, fp.kappa)
        np.testing.assert_allclose(f_ab, -f_ba, rtol=1e-12, atol=1e-300)
        dist = float(np.hypot(*(pa - pb)[0]))
        mag = float(np.hypot(*f_ab[0]))
        # pushes a away from b, with the weight of (25) corrected
        assert float(np.dot(f_ab[0], (pa - pb)[0])) >= 0.0
        z = fp.alpha_avoid * (dist - fp.dR_avoid)
        ref = f.kappa / (1.0 + math.exp(z)) if z < 700 else f.kappa * math.exp(-z)
        assert mag == pytest.approx(ref, rel=1e-9, abs=1e-300)
        forces.append(mag)
    assert forces[0] >= forces[1] * (1.0 - 1e-12)  # up to rounding where S_avoid is flat
    if far - near > 1e-6 * far and forces[1] > 1e-290:
        z1 = fp.alpha_avoid * (near - fp.dR_avoid)
        z2 = fp.alpha_avoid * (far - fp.dR_avoid)
        if z2 - z1 > 1e-6 and z1 > -30:  # resolvable in double precision: strictly weaker
            assert forces[0] > forces[1]


def test_property_helpers_agree_with_library_distance():
    """The tests' independent frame and distance agree with Formation.r (16)."""
    f = Formation(R_star=10.0, gamma=0.4, dR_in=1.0, dR_out=1.0, dR_avoid=1.0,
                  center=(3.0, -4.0), heading=2.0)
    p = world_points(f, np.array([0.5, 1.0, 2.0]), np.array([0.1, 1.0, 4.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(frame_and_r(f, p)[1], f.r(p), rtol=1e-12)
    np.testing.assert_allclose(frame_and_r(f, p)[1], [5.0, 10.0, 20.0], rtol=1e-12)
