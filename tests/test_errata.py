"""Pins the resolution of each erratum of the paper listed in docs/errata.md (E1..E22).

Each test checks what swarmband does. Where it makes sense, it also works out the printed
equation and shows that it cannot be right. The helpers named ``_printed_*`` copy the
paper's printed forms exactly, errors included. Nothing in swarmband uses them.
Equation numbers (n) are the paper's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmband import get_preset, robot_velocity, swarm_velocity
from swarmband.fields import (
    alpha_avoid,
    alpha_in,
    alpha_out,
    alpha_perp,
    avoid_bound,
    combined_field,
    ellipse_perimeter,
    ellipse_perimeter_exact,
    elliptic_distance,
    formation_field,
    line_field,
    n_perp,
    outward_normal,
    pairwise_avoidance,
    s_avoid,
    s_in,
    s_out,
    sgn,
    surface,
    surface_gradient,
    tangent,
    to_formation_frame,
    to_world_frame,
    weight,
)
from swarmband.formations import Formation, propose
from swarmband.formations.shapes import line

# Table II, the ellipse row; also used for the paper-ellipse preset.
ELLIPSE = dict(R_star=24.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=4.4, kappa=1.0,
               epsilon=0.001)


def _ellipse(**changes: float) -> Formation:
    return Formation.model_validate({**ELLIPSE, **changes})


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z-component of the cross product of 2-D vectors ``[..., 2]``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _ellipse_points(R_star: float, gamma: float, n: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Points on swarmband's R* ellipse (semi-axes R*, gamma R*) and the curve's tangents."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False) + 0.1
    pts = np.stack([R_star * np.cos(t), gamma * R_star * np.sin(t)], axis=-1)
    tangents = np.stack([-R_star * np.sin(t), gamma * R_star * np.cos(t)], axis=-1)
    return pts, tangents


# --- the printed forms, as printed -------------------------------------------------------


def _printed_rotation(p: np.ndarray, c: np.ndarray, phi: float) -> np.ndarray:
    """(3): x_rot = cos(phi) dx - sin(phi) dy, y_rot = sin(phi) dx + cos(phi) dy."""
    d = np.asarray(p, dtype=float) - np.asarray(c, dtype=float)
    cph, sph = math.cos(phi), math.sin(phi)
    return np.stack([cph * d[..., 0] - sph * d[..., 1], sph * d[..., 0] + cph * d[..., 1]], -1)


def _printed_r(pf: np.ndarray, gamma: float) -> np.ndarray:
    """(4), (9), (15), (16): sqrt(x^2 + gamma^2 y^2)."""
    return np.sqrt(pf[..., 0] ** 2 + gamma**2 * pf[..., 1] ** 2)


def _printed_gradient(pf: np.ndarray, alpha: float, gamma: float) -> np.ndarray:
    """(1) and (2): f = exp(-alpha (x^2 + gamma y^2)), d = -2 alpha f (x, gamma y)."""
    f = np.exp(-alpha * (pf[..., 0] ** 2 + gamma * pf[..., 1] ** 2))
    return np.stack([-2 * alpha * f * pf[..., 0], -2 * alpha * gamma * f * pf[..., 1]], -1)


def _printed_s_in(r, a_in: float, R_star: float, dR_in: float):
    """(12): 1 - 1 / (1 + exp(alpha_in (r - (R* - dR_in))))."""
    return 1.0 - 1.0 / (1.0 + np.exp(a_in * (np.asarray(r) - (R_star - dR_in))))


def _printed_s_out(r, a_out: float, R_star: float, dR_out: float):
    """(13): 1 - 1 / (1 + exp(-alpha_out (r - (R* + dR_out))))."""
    return 1.0 - 1.0 / (1.0 + np.exp(-a_out * (np.asarray(r) - (R_star + dR_out))))


def _printed_s_avoid(r, a: float, dR_avoid: float, kappa: float):
    """(25): kappa - kappa / (1 + exp(alpha_avoid (sqrt(r_avoid) - dR_avoid)))."""
    return kappa - kappa / (1.0 + np.exp(a * (np.sqrt(np.asarray(r)) - dR_avoid)))


def _printed_bound(R_star: float, gamma: float, n: int) -> float:
    """(29): pi sqrt(2 (R*^2 + gamma R*^2) - (R*^2 - gamma R*^2)^2 / 2) / N, NaN if < 0."""
    radicand = 2 * (R_star**2 + gamma * R_star**2) - (R_star**2 - gamma * R_star**2) ** 2 / 2
    return float(np.pi * np.sqrt(radicand) / n) if radicand >= 0 else math.nan


def _printed_radicand(R_star: float, gamma: float) -> float:
    return 2 * (R_star**2 + gamma * R_star**2) - (R_star**2 - gamma * R_star**2) ** 2 / 2


# --- E1: gamma ----------------------------------------------------------------------------


def test_e01_gamma_is_b_over_a_semi_axes_r_star_and_gamma_r_star() -> None:
    f = _ellipse()
    assert f.semi_axes == (24.0, 12.0)
    # swarmband: the R* ellipse passes through (R*, 0) and (0, gamma R*).
    on = np.array([[24.0, 0.0], [0.0, 12.0], [-24.0, 0.0], [0.0, -12.0]])
    np.testing.assert_allclose(f.r(on), 24.0)
    # Off the axes too: the parametric ellipse (R* cos t, gamma R* sin t) has r = R*.
    pts, _ = _ellipse_points(24.0, 0.5)
    np.testing.assert_allclose(elliptic_distance(pts, 0.5), 24.0, rtol=1e-12)
    # B = gamma R* < A: y is the short axis ("skinnier", Section V-A; Table I YLength/XLength).
    assert f.r(np.array([[0.0, 20.0]]))[0] > f.R_star > f.r(np.array([[20.0, 0.0]]))[0]


def test_e01_printed_ellipses_are_wider_in_y() -> None:
    R, g = 24.0, 0.5
    # (4): x^2 + gamma^2 y^2 = R*^2 passes through (0, R*/gamma) = (0, 48): B/A = 2 = 1/gamma.
    assert _printed_r(np.array([0.0, R / g]), g) == pytest.approx(R)
    # ... and puts swarmband's (0, gamma R*) = (0, 12) deep inside, at printed r = 6.
    assert _printed_r(np.array([0.0, g * R]), g) == pytest.approx(6.0)
    # (1)'s level set x^2 + gamma y^2 = R*^2 passes through (0, R*/sqrt(gamma)) ~ (0, 33.9):
    # (1) and (4) do not even describe the same ellipse.
    y1 = R / math.sqrt(g)
    assert y1 == pytest.approx(33.94, abs=0.01)
    assert _printed_r(np.array([0.0, y1]), g) != pytest.approx(R)


# --- E2: rotation (3) ---------------------------------------------------------------------


def test_e02_formation_frame_is_r_minus_phi() -> None:
    c = np.array([5.0, -3.0])
    for phi in (0.3, math.pi / 2, 2.0, -1.2):
        ahead = c + 10.0 * np.array([math.cos(phi), math.sin(phi)])
        left = c + 4.0 * np.array([-math.sin(phi), math.cos(phi)])
        np.testing.assert_allclose(to_formation_frame(ahead, c, phi), [10.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(to_formation_frame(left, c, phi), [0.0, 4.0], atol=1e-12)
        # to_world_frame is its inverse for vectors.
        v = np.array([0.7, -1.9])
        np.testing.assert_allclose(
            to_formation_frame(c + to_world_frame(v, phi), c, phi), v, atol=1e-12
        )


def test_e02_printed_rotation_puts_the_point_ahead_on_the_wrong_side() -> None:
    c = np.zeros(2)
    phi = math.pi / 2  # the formation heads along world +y
    ahead = np.array([0.0, 10.0])
    # (3) as printed: the point ahead ends up behind the centre, at x_rot = -10.
    np.testing.assert_allclose(_printed_rotation(ahead, c, phi), [-10.0, 0.0], atol=1e-12)
    # For phi = pi/4 the printed rotation puts it off to the side, at 2 phi = 90 degrees.
    q = 10.0 * np.array([math.cos(math.pi / 4), math.sin(math.pi / 4)])
    np.testing.assert_allclose(_printed_rotation(q, c, math.pi / 4), [0.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(to_formation_frame(q, c, math.pi / 4), [10.0, 0.0], atol=1e-12)
    # A formation heading +y: its front point (x = R*) lies ahead in the world.
    f = _ellipse(heading=phi)
    assert f.r(np.array([[0.0, 24.0]]))[0] == pytest.approx(24.0)  # front, on R*
    assert f.r(np.array([[12.0, 0.0]]))[0] == pytest.approx(24.0)  # world +x is its y side


# --- E3: S_in, S_out, W and the Appendix --------------------------------------------------


def test_e03_printed_s_in_s_out_are_one_minus_eps_at_r_star() -> None:
    f = _ellipse()
    eps, R = f.epsilon, f.R_star
    a_in, a_out = alpha_in(f.dR_in, eps), alpha_out(f.dR_out, eps)  # (18), (19), as printed
    assert a_in > 0 and a_out > 0
    assert _printed_s_in(R, a_in, R, f.dR_in) == pytest.approx(1 - eps)
    assert _printed_s_out(R, a_out, R, f.dR_out) == pytest.approx(1 - eps)
    # swarmband: S_in(R*) = S_out(R*) = eps, as the text after (17) requires.
    assert s_in(R, a_in, R, f.dR_in) == pytest.approx(eps, rel=1e-9)
    assert s_out(R, a_out, R, f.dR_out) == pytest.approx(eps, rel=1e-9)
    # S_in = 1/2 at R_in and S_out = 1/2 at R_out.
    assert s_in(f.R_in, a_in, R, f.dR_in) == pytest.approx(0.5)
    assert s_out(f.R_out, a_out, R, f.dR_out) == pytest.approx(0.5)
    # swarmband's functions are exactly the complements of the printed ones.
    r = np.linspace(0.0, 60.0, 601)
    np.testing.assert_allclose(s_in(r, a_in, R, f.dR_in), 1 - _printed_s_in(r, a_in, R, f.dR_in),
                               atol=1e-12)
    np.testing.assert_allclose(s_out(r, a_out, R, f.dR_out),
                               1 - _printed_s_out(r, a_out, R, f.dR_out), atol=1e-12)


@pytest.mark.parametrize(("dR_in", "dR_out"), [(2.0, 2.0), (1.0, 3.0), (5.0, 0.5)])
def test_e03_weight_zero_at_r_star_positive_inside_negative_outside(dR_in, dR_out) -> None:
    f = _ellipse(dR_in=dR_in, dR_out=dR_out)
    args = (f.alpha_in, f.alpha_out, f.R_star, f.dR_in, f.dR_out)
    assert weight(f.R_star, *args) == pytest.approx(0.0, abs=1e-12)
    r = np.linspace(0.0, 80.0, 4001)
    w = weight(r, *args)
    assert np.all(np.diff(w) <= 0)  # decreasing (it saturates at +-1 in floating point)
    near = (r > f.R_in - 2 * dR_in) & (r < f.R_out + 2 * dR_out)
    assert np.all(np.diff(w[near]) < 0)  # strictly, across the band
    assert np.all(w[r < f.R_star - 1e-9] > 0)
    assert np.all(w[r > f.R_star + 1e-9] < 0)


def test_e03_appendix_substitutes_minus_18_and_states_40_with_the_wrong_sign() -> None:
    f = _ellipse(dR_in=1.0, dR_out=3.0)
    eps, R, dRi, dRo = f.epsilon, f.R_star, f.dR_in, f.dR_out
    a_in, a_out = alpha_in(dRi, eps), alpha_out(dRo, eps)
    # (38) writes alpha = ln(eps / (1 - eps)) / dR: the negative of (18), (19).
    assert math.log(eps / (1 - eps)) / dRi == pytest.approx(-a_in)
    assert math.log(eps / (1 - eps)) / dRo == pytest.approx(-a_out)
    r = np.array([R - 1.5, R - 0.1, R + 0.1, R + 1.5])
    # (31) and (13) agree: 1 / (1 + exp(alpha_out (r - R_out))) is (13) rewritten (no erratum).
    np.testing.assert_allclose(1 / (1 + np.exp(a_out * (r - f.R_out))),
                               _printed_s_out(r, a_out, R, dRo), rtol=1e-12)
    # (32)-(36): the numerator of W is exp(e37) - 1, with e37 the exponent (37).
    e37 = a_in * (r - f.R_in) + a_out * (r - f.R_out)
    w_printed = _printed_s_in(r, a_in, R, dRi) - _printed_s_out(r, a_out, R, dRo)
    np.testing.assert_array_equal(np.sign(w_printed), np.sign(np.expm1(e37)))
    # (39)'s "dR_in/dR_in - dR_out/dR_out" is 1 - 1 = 0, so (37) = (40) (no erratum there).
    e40 = math.log((1 - eps) / eps) * (1 / dRi + 1 / dRo) * (r - R)
    np.testing.assert_allclose(e37, e40, rtol=1e-12)
    # With (18), (19) as printed, (40) < 0 inside and > 0 outside. So the printed W is < 0
    # inside and > 0 outside, the opposite of what the Appendix claims for W.
    assert list(np.sign(w_printed)) == [-1, -1, 1, 1]
    # With the Appendix's own alpha of (38), (40) changes sign. Then it is > 0 inside, the
    # opposite of the Appendix's closing sentence.
    e40_appendix = math.log(eps / (1 - eps)) * (1 / dRi + 1 / dRo) * (r - R)
    assert list(np.sign(e40_appendix)) == [1, 1, -1, -1]
    # swarmband: the Appendix's claim holds. W > 0 for r < R* and W < 0 for r > R*.
    w = weight(r, f.alpha_in, f.alpha_out, R, dRi, dRo)
    assert list(np.sign(w)) == [1, 1, -1, -1]
    np.testing.assert_allclose(w, -w_printed, atol=1e-12)


def test_e03_same_vector_field_as_printed_weights_times_inward_direction() -> None:
    f = _ellipse(dR_in=1.5, dR_out=3.0, heading=0.7, center=(3.0, -2.0))
    fp = f.field_params()
    rng = np.random.default_rng(3)
    p = np.asarray(f.center) + rng.uniform(-40.0, 40.0, (200, 2))
    pf = f.to_frame(p)
    r = elliptic_distance(pf, f.gamma)
    w_printed = (_printed_s_in(r, f.alpha_in, f.R_star, f.dR_in)
                 - _printed_s_out(r, f.alpha_out, f.R_star, f.dR_out))
    inward = -outward_normal(pf, f.gamma)  # direction of G+ = (d_x, d_y), normalised (E11)
    expected = to_world_frame(w_printed[:, None] * inward, f.heading)
    got = formation_field(p, f.center, f.heading, fp, perp=0.0)
    np.testing.assert_allclose(got, expected, atol=1e-12)
    # The field points outward inside the R* ellipse and inward outside it.
    radial = np.einsum("nk,nk->n", to_formation_frame(got + f.center, f.center, f.heading),
                       outward_normal(pf, f.gamma))
    assert np.all(radial[r < f.R_star - 0.05] > 0)
    assert np.all(radial[r > f.R_star + 0.05] < 0)


# --- E4: the perpendicular ------------------------------------------------------------------


def test_e04_printed_perpendicular_is_not_perpendicular_but_tangent_is() -> None:
    f = _ellipse()
    pts, curve_t = _ellipse_points(f.R_star, f.gamma, 32)
    d = surface_gradient(pts, 1.0 / f.R_star**2, f.gamma)  # (d_x, d_y), G+
    printed = np.stack([d[:, 0], -d[:, 1]], -1)  # (d_x, -d_y)
    dots = np.einsum("nk,nk->n", printed, d) / np.einsum("nk,nk->n", d, d)
    assert np.max(np.abs(dots)) > 0.9  # far from perpendicular
    # On the axes (d_x, -d_y) is parallel (radial), not perpendicular, to (d_x, d_y).
    top = surface_gradient(np.array([0.0, 12.0]), 1.0 / 576, 0.5)
    assert top[0] == 0.0 and _cross([top[0], -top[1]], top) == 0.0
    # swarmband: the tangent is the normal turned by +90 degrees and follows the ellipse.
    n = outward_normal(pts, f.gamma)
    t = tangent(n)
    np.testing.assert_allclose(np.einsum("nk,nk->n", t, n), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(t, axis=-1), 1.0)
    np.testing.assert_allclose(_cross(t, curve_t), 0.0, atol=1e-9)


def test_e04_band_flow_runs_to_the_front() -> None:
    f = _ellipse()
    fp = f.field_params()
    pts, _ = _ellipse_points(f.R_star, f.gamma, 32)
    pts = pts[np.abs(pts[:, 1]) > 1.0]  # SGN is about 0 within ~1 m of the x-axis
    v = formation_field(pts, (0.0, 0.0), 0.0, fp)
    ang = np.arctan2(pts[:, 1] / f.gamma, pts[:, 0])
    # on R* the weight W is 0; the flow moves the robot's angle towards 0 (the front point +x)
    dang = _cross(pts, v)  # sign of d(angle)/dt for the moving point
    assert np.all(np.sign(dang) == -np.sign(ang))
    back = formation_field(pts, (0.0, 0.0), 0.0, fp, flow=-1.0)
    np.testing.assert_allclose(back, -v, atol=1e-12)


# --- E5: alpha_perp per side ---------------------------------------------------------------


def test_e05_n_perp_is_eps_at_both_band_edges_for_asymmetric_bands() -> None:
    f = _ellipse(dR_in=1.0, dR_out=3.0)
    eps = f.epsilon
    # printed (22) with dR_out for both sides: N_perp(R_in) = eps^(1/9) ~ 0.46, not small.
    a22 = -math.log(eps) / f.dR_out**2
    printed_at_r_in = math.exp(-a22 * f.dR_in**2)
    assert printed_at_r_in == pytest.approx(eps ** (1 / 9))
    assert printed_at_r_in > 0.4
    # swarmband: (22) per side.
    assert f.alpha_perp_in == pytest.approx(alpha_perp(1.0, eps))
    assert f.alpha_perp_out == pytest.approx(alpha_perp(3.0, eps))
    np_ = (f.R_star, f.alpha_perp_in, f.alpha_perp_out)
    assert n_perp(f.R_in, *np_) == pytest.approx(eps)
    assert n_perp(f.R_out, *np_) == pytest.approx(eps)
    assert n_perp(f.R_star, *np_) == 1.0
    h = 1e-6  # continuous with zero slope at R*
    assert n_perp(f.R_star - h, *np_) == pytest.approx(1.0, abs=1e-9)
    assert n_perp(f.R_star + h, *np_) == pytest.approx(1.0, abs=1e-9)
    # The symmetric case is (22) exactly.
    g = _ellipse()
    assert g.alpha_perp_in == g.alpha_perp_out == pytest.approx(-math.log(eps) / 4.0)


# --- E6: S_avoid (25) ----------------------------------------------------------------------


def test_e06_printed_s_avoid_grows_with_distance_corrected_decays() -> None:
    f = _ellipse()
    a, dR, k = f.alpha_avoid, f.dR_avoid, f.kappa
    r = np.linspace(0.0, 100.0, 1001)
    printed = _printed_s_avoid(r, a, dR, k)
    assert np.all(np.diff(printed) > 0)  # strongest far away
    assert printed[0] == pytest.approx(f.epsilon)  # weakest at contact
    assert printed[-1] > 0.999 * k  # ~kappa 100 m away
    sb = s_avoid(r, a, dR, k)
    assert np.all(np.diff(sb[r < 20]) < 0)
    assert np.all(np.diff(sb) <= 0)
    assert sb[0] == pytest.approx(k - f.epsilon)
    assert sb[-1] < 1e-40


def test_e06_printed_sqrt_makes_s_avoid_depend_on_the_unit() -> None:
    # The same set-up, 3 m from a neighbour with dR_avoid = 4.4 m, in metres and in centimetres.
    def both(scale: float) -> tuple[float, float]:
        dR, r = 4.4 * scale, 3.0 * scale
        a = alpha_avoid(dR, 1.0, 0.001)
        return float(_printed_s_avoid(r, a, dR, 1.0)), float(s_avoid(r, a, dR, 1.0))

    printed_m, sb_m = both(1.0)
    printed_cm, sb_cm = both(100.0)
    assert abs(printed_m - printed_cm) > 0.01
    assert sb_m == pytest.approx(sb_cm, rel=1e-12)
    assert sb_m == pytest.approx(0.9, abs=0.01)


# --- E7: weighting the repulsion once -------------------------------------------------------


def test_e07_repulsion_is_s_avoid_times_unit_vector_once() -> None:
    f = _ellipse()
    a, dR, k = f.alpha_avoid, f.dR_avoid, f.kappa
    q = np.array([[0.0, 0.0]])
    for dist in (0.1, 2.0, 4.4, 7.0):
        p = np.array([[dist * 0.6, dist * 0.8]])
        v = pairwise_avoidance(p, q, None, a, dR, k)[0]
        s = s_avoid(dist, a, dR, k)
        np.testing.assert_allclose(v, s * np.array([0.6, 0.8]), rtol=1e-12)
    # Printed (26) then (28): S_avoid^2 (p - q), magnitude S^2 d. Even with the corrected S,
    # a neighbour 0.1 m away would push with ~0.1, a tenth of the unit formation field.
    d = 0.1
    assert s_avoid(d, a, dR, k) ** 2 * d < 0.1
    assert s_avoid(d, a, dR, k) > 0.99
    # With the printed S of (25), a member 50 m away would push with ~50 (unbounded in d).
    assert _printed_s_avoid(50.0, a, dR, k) ** 2 * 50.0 > 45.0
    assert s_avoid(50.0, a, dR, k) < 1e-20


# --- E8: the last term of (28) --------------------------------------------------------------


def test_e08_last_term_of_28_is_the_tangent_not_the_gradient() -> None:
    f = _ellipse()
    fp = f.field_params()
    pts, _ = _ellipse_points(f.R_star, f.gamma, 24)
    pts = pts[np.abs(pts[:, 1]) > 1.0]
    v = combined_field(pts, (0.0, 0.0), 0.0, fp, np.empty((0, 2)))
    np.testing.assert_allclose(v, formation_field(pts, (0.0, 0.0), 0.0, fp), atol=0)
    n = outward_normal(pts, f.gamma)
    # On R*, W = 0, and swarmband's vector is all along the band, with length |SGN|.
    np.testing.assert_allclose(np.einsum("nk,nk->n", v, n), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1),
                               np.abs(sgn(pts[:, 1], fp.alpha_perp_out)), rtol=1e-9)
    assert np.all(np.linalg.norm(v, axis=-1) > 0.5)
    # Printed (28): SGN * N_perp * (d_x, d_y) is radial. It cannot move a robot along the band.
    d = surface_gradient(pts, 1.0 / f.R_star**2, f.gamma)
    printed = sgn(pts[:, 1], fp.alpha_perp_out)[:, None] * d
    np.testing.assert_allclose(_cross(printed, n), 0.0, atol=1e-15)


# --- E9: the bound (29) -------------------------------------------------------------------


def test_e09_printed_29_is_sqrt_of_negative_for_table_ii_ellipse() -> None:
    assert _printed_radicand(24.0, 0.5) == pytest.approx(-39744.0)
    assert math.isnan(_printed_bound(24.0, 0.5, 10))
    assert _printed_radicand(12.0, 0.5) < 0  # Table III, before the influx
    with pytest.raises(ValueError, match="math domain"):
        math.sqrt(_printed_radicand(24.0, 0.5))
    # For a circle (gamma = 1) the printed (29) reduces to 2 pi R* / N and is right.
    assert _printed_bound(12.0, 1.0, 10) == pytest.approx(2 * math.pi * 12 / 10)
    assert _printed_bound(100.0, 1.0, 10) == pytest.approx(avoid_bound(100.0, 1.0, 10))


def test_e09_ramanujans_first_approximation_is_39_times_closer() -> None:
    """The perimeter of (29), corrected, against Ramanujan's first approximation at b/a = 0.2:
    0.81 % low against 0.021 %, about 39 times (docs/errata.md, E9)."""
    a, b = 1.0, 0.2
    exact = ellipse_perimeter_exact(a, b)
    ramanujan = math.pi * (3 * (a + b) - math.sqrt((3 * a + b) * (a + 3 * b)))
    err29 = (ellipse_perimeter(a, b) - exact) / exact
    err_r = (ramanujan - exact) / exact
    assert err29 == pytest.approx(-0.0081, abs=5e-5)
    assert err_r == pytest.approx(-0.00021, abs=5e-6)
    assert abs(err29 / err_r) == pytest.approx(39, abs=1)


def test_e09_corrected_bound_is_perimeter_over_n() -> None:
    a, b = 24.0, 12.0
    p = ellipse_perimeter(a, b)
    assert p == pytest.approx(math.pi * math.sqrt(2 * (a * a + b * b) - (a - b) ** 2 / 2))
    assert p == pytest.approx(ellipse_perimeter_exact(a, b), rel=1e-3)
    assert avoid_bound(24.0, 0.5, 10) == pytest.approx(11.62, abs=0.01)
    f = _ellipse()
    assert f.perimeter == pytest.approx(p)
    assert f.dR_avoid_max(10) == pytest.approx(p / 10)
    assert f.derived(10)["dR_avoid_max"] == pytest.approx(p / 10)
    assert f.dR_avoid <= f.dR_avoid_max(10)  # Table II's 4.4 m fits
    # The documented accuracy (it errs low).
    for q, tol in ((0.5, 1e-3), (0.2, 1e-2), (0.05, 3e-2)):
        approx_p, exact = ellipse_perimeter(1.0, q), ellipse_perimeter_exact(1.0, q)
        assert exact * (1 - tol) < approx_p <= exact


# --- E10: the band (11) --------------------------------------------------------------------


def test_e10_band_is_r_in_to_r_out() -> None:
    f = _ellipse()
    assert (f.R_in, f.R_out) == (22.0, 26.0)
    xs = np.array([5.0, 21.9, 22.0, 24.0, 26.0, 26.1, 50.0])
    inside = f.in_band(np.stack([xs, np.zeros_like(xs)], -1))
    assert list(inside) == [False, False, True, True, True, False, False]
    # the y-axis too, at r = 2 |y| (gamma = 0.5)
    assert list(f.in_band(np.array([[0.0, 10.9], [0.0, 11.0], [0.0, 13.0], [0.0, 13.1]]))) == [
        False, True, True, False]
    # Printed (11): (R* - R_in) <= r <= (R* + R_out), that is 2 <= r <= 50. It holds at
    # r = 5, near the centre, and at r = 50, far outside the band.
    lo, hi = f.R_star - f.R_in, f.R_star + f.R_out
    assert (lo, hi) == (2.0, 50.0)
    assert lo <= 5.0 <= hi and lo <= 50.0 <= hi


# --- E11: the normalised direction ---------------------------------------------------------


def test_e11_far_robot_gets_unit_vector_not_vanishing_gradient() -> None:
    f = _ellipse()
    fp = f.field_params()
    p = np.array([[100 * f.R_star, 0.0], [0.0, -100 * f.R_star], [3 * f.R_star, 2 * f.R_star]])
    for alpha in (1.0 / f.R_star**2, 1e-3):  # (1) gives no value for alpha; any alpha > 0
        g = surface_gradient(p[:2], alpha, f.gamma)
        assert np.all(np.linalg.norm(g, axis=-1) < 1e-300)
    v = formation_field(p, f.center, f.heading, fp)
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), 1.0, rtol=1e-9)
    inward = -outward_normal(p, f.gamma)
    np.testing.assert_allclose(v, inward, atol=1e-9)
    # The normal has unit length at any distance and is zero only at the centre, as in (8).
    n = outward_normal(np.array([[1e7, 3e6], [1e-9, 0.0], [0.0, 0.0]]), f.gamma)
    np.testing.assert_allclose(np.linalg.norm(n[:2], axis=-1), 1.0)
    assert np.all(n[2] == 0.0)
    # The gradient of swarmband's surface points the other way along the same line.
    q = np.array([[7.0, 3.0]])
    g = surface_gradient(q, 1e-3, f.gamma)
    np.testing.assert_allclose(-g / np.linalg.norm(g), outward_normal(q, f.gamma), rtol=1e-12)
    assert surface(np.zeros((1, 2)), 1e-3, f.gamma)[0] == 1.0


# --- E12: the direction (8) is not normal to the R* ellipse ---------------------------------


def test_e12_direction_of_8_is_not_normal_to_the_r_star_ellipse_of_4() -> None:
    R, g = 24.0, 0.5
    t = math.pi / 4
    # The printed R* ellipse (4): x^2 + gamma^2 y^2 = R*^2, i.e. (R* cos t, (R*/gamma) sin t).
    pt = np.array([R * math.cos(t), R / g * math.sin(t)])
    curve = np.array([-R * math.sin(t), R / g * math.cos(t)])
    assert _printed_r(pt, g) == pytest.approx(R)
    printed_dir = np.array([pt[0], g * pt[1]]) / _printed_r(pt, g)  # (8), (9)
    assert np.linalg.norm(printed_dir) == pytest.approx(1.0)  # (9) does normalise it ...
    assert abs(printed_dir @ curve) / np.linalg.norm(curve) > 0.1  # ... but it is not normal
    # (2) is (1)'s true gradient and has the same direction, (x, gamma y): normal to (1)'s
    # level sets, not to (4)'s.
    d = _printed_gradient(pt, 1e-3, g)
    np.testing.assert_allclose(-d / np.linalg.norm(d), printed_dir, rtol=1e-12)
    # swarmband: the direction is grad(r), normal to its own R* ellipse everywhere.
    pts, curve_t = _ellipse_points(R, g, 32)
    n = outward_normal(pts, g)
    np.testing.assert_allclose(np.einsum("nk,nk->n", n, curve_t), 0.0, atol=1e-9)


# --- E13: vectors back to the world frame ---------------------------------------------------


def test_e13_field_is_rotated_back_to_the_world_frame() -> None:
    f = _ellipse(heading=math.pi / 2, center=(10.0, 20.0))
    fp = f.field_params()
    c = np.asarray(f.center)
    p = c + np.array([[0.0, 3 * f.R_star]])  # ahead of the formation, far outside
    v = formation_field(p, f.center, f.heading, fp)
    np.testing.assert_allclose(v[0], [0.0, -1.0], atol=1e-9)  # back towards the centre
    # The same vector in formation-frame components, not rotated back: (-1, 0), world -x.
    v_frame = formation_field(f.to_frame(p), (0.0, 0.0), 0.0, fp)
    np.testing.assert_allclose(v_frame[0], [-1.0, 0.0], atol=1e-9)
    rng = np.random.default_rng(1)
    q = c + rng.uniform(-40, 40, (50, 2))
    np.testing.assert_allclose(
        formation_field(q, f.center, f.heading, fp),
        to_world_frame(formation_field(f.to_frame(q), (0.0, 0.0), 0.0, fp), f.heading),
        atol=1e-12,
    )


# --- E14: (15) -> (16) drops the rotation ----------------------------------------------------


def test_e14_r_uses_rotated_coordinates_16_is_wrong_for_rotated_ellipses() -> None:
    c = np.array([1.0, 2.0])
    rng = np.random.default_rng(2)
    p = c + rng.uniform(-30, 30, (100, 2))
    rotated = elliptic_distance(to_formation_frame(p, c, 1.1), 0.5)
    unrotated = elliptic_distance(p - c, 0.5)  # what (16) does: the rotation is gone
    assert np.max(np.abs(rotated - unrotated)) > 5.0
    # (16) holds only for gamma = 1 (or phi a multiple of pi).
    np.testing.assert_allclose(elliptic_distance(to_formation_frame(p, c, 1.1), 1.0),
                               elliptic_distance(p - c, 1.0), rtol=1e-12)
    np.testing.assert_allclose(elliptic_distance(to_formation_frame(p, c, math.pi), 0.5),
                               unrotated, rtol=1e-12)
    f = _ellipse(heading=math.pi / 2, center=(1.0, 2.0))
    ahead = c + np.array([[0.0, 24.0]])
    assert f.r(ahead)[0] == pytest.approx(24.0)
    assert elliptic_distance(ahead - c, 0.5)[0] == pytest.approx(48.0)
    # With the printed gamma^2 convention, (16) gives 12 at the same point, also not R*.
    assert _printed_r(ahead - c, 0.5)[0] == pytest.approx(12.0)


# --- E15: which function is large where (text after (17)) ------------------------------------


def test_e15_s_in_is_largest_near_the_centre_s_out_far_away() -> None:
    f = _ellipse()
    R = f.R_star
    r = np.array([0.0, 10.0, 40.0, 100.0])
    si = s_in(r, f.alpha_in, R, f.dR_in)
    so = s_out(r, f.alpha_out, R, f.dR_out)
    assert si[0] > 0.999 and si[-1] < 1e-6  # S_in dies out away from the centre
    assert so[0] < 1e-6 and so[-1] > 0.999  # S_out dies out towards the centre
    # The sentence after (17) describes the printed functions: printed S_out is largest
    # near the centre and printed S_in far away, the opposite of the text before (12).
    assert _printed_s_out(0.0, f.alpha_out, R, f.dR_out) > 0.999
    assert _printed_s_in(100.0, f.alpha_in, R, f.dR_in) > 0.999


# --- E16: the parameter domain ---------------------------------------------------------------


def test_e16_eps_below_one_half_and_kappa_above_two_eps() -> None:
    assert alpha_in(2.0, 0.5) == 0.0  # S_in flat: no limiting at all
    assert alpha_in(2.0, 0.6) < 0  # S_in would rise with r
    assert alpha_out(2.0, 0.6) < 0
    assert alpha_avoid(4.4, 0.002, 0.001) == 0.0  # kappa = 2 eps: S_avoid flat
    assert alpha_avoid(4.4, 0.0015, 0.001) < 0
    with pytest.raises(ValueError, match="math domain"):
        alpha_avoid(4.4, 0.0005, 0.001)  # kappa < eps: (27) has no logarithm
    # kappa = 10 keeps kappa > 2 eps, so that it is the range of eps that rejects these.
    for bad, msg in ((dict(epsilon=0.5, kappa=10.0), "epsilon = 0.5 is not allowed"),
                     (dict(epsilon=0.7, kappa=10.0), "epsilon = 0.7 is not allowed"),
                     (dict(epsilon=0.0), "epsilon = 0.0 is not allowed"),
                     (dict(kappa=0.002), "kappa = 0.002 is not allowed"),
                     (dict(kappa=0.001), "kappa = 0.001 is not allowed"),
                     (dict(dR_in=24.0), "dR_in = 24.0 is not allowed")):
        with pytest.raises(ValueError, match=msg):
            _ellipse(**bad)
    ok = _ellipse(epsilon=0.499, kappa=1.0)
    assert ok.alpha_in > 0 and ok.alpha_out > 0 and ok.alpha_perp_in > 0
    assert _ellipse(kappa=0.0021).alpha_avoid > 0


# --- E17: SGN reuses alpha_perp on a length --------------------------------------------------


def test_e17_sgn_uses_alpha_perp_out_so_it_is_not_scale_free() -> None:
    f = _ellipse()
    fp = f.field_params()
    # On R* (W = 0, N_perp = 1) the field's component along the tangent is SGN(alpha_perp, y).
    pts, _ = _ellipse_points(f.R_star, f.gamma, 12)
    v = formation_field(pts, (0.0, 0.0), 0.0, fp)
    along = np.einsum("nk,nk->n", v, tangent(outward_normal(pts, f.gamma)))
    np.testing.assert_allclose(along, sgn(pts[:, 1], fp.alpha_perp_out), atol=1e-12)
    np.testing.assert_allclose(sgn(pts[:, 1], fp.alpha_perp_out),
                               1 - 2 / (1 + np.exp(-fp.alpha_perp_out * pts[:, 1])), atol=1e-12)
    # Scale every length by 10: W and N_perp at the scaled points stay the same, SGN does not
    # (alpha_perp is in 1/m^2, y_rot in m).
    g = _ellipse(R_star=240.0, dR_in=20.0, dR_out=20.0, dR_avoid=44.0)
    r, y = 23.0, 1.0
    assert g.alpha_perp_out == pytest.approx(f.alpha_perp_out / 100)
    assert weight(10 * r, g.alpha_in, g.alpha_out, g.R_star, g.dR_in, g.dR_out) == pytest.approx(
        weight(r, f.alpha_in, f.alpha_out, f.R_star, f.dR_in, f.dR_out))
    assert n_perp(10 * r, g.R_star, g.alpha_perp_in, g.alpha_perp_out) == pytest.approx(
        n_perp(r, f.R_star, f.alpha_perp_in, f.alpha_perp_out))
    assert abs(sgn(10 * y, g.alpha_perp_out)) < 0.5 * abs(sgn(y, f.alpha_perp_out))


def test_e17_sgn_is_half_at_ln3_over_alpha_perp() -> None:
    """SGN = -tanh(alpha_perp y / 2): |SGN| = 1/2 at |y| = ln 3 / alpha_perp, 0.64 m for
    Table II's dR = 2, 2.5 m for Table IV's dR = 4 and 0.16 m for dR = 1 (eps = 0.001)."""
    for dR, width in ((2.0, 0.64), (4.0, 2.5), (1.0, 0.16)):
        alpha = -math.log(0.001) / dR**2  # (22)
        y = math.log(3.0) / alpha
        assert y == pytest.approx(width, rel=0.02)
        assert abs(sgn(np.array([y, -y]), alpha)) == pytest.approx([0.5, 0.5], abs=1e-12)
        assert sgn(np.array([y]), alpha)[0] == pytest.approx(-math.tanh(alpha * y / 2))


# --- E18: (27) against (25) ------------------------------------------------------------------


def test_e18_s_avoid_is_half_kappa_at_dR_avoid_and_eps_at_twice_it() -> None:
    for kappa, eps, dR in ((1.0, 0.001, 4.4), (2.5, 0.01, 3.0)):
        a = alpha_avoid(dR, kappa, eps)
        assert a == pytest.approx(math.log((kappa - eps) / eps) / dR)  # (27) as printed
        assert s_avoid(dR, a, dR, kappa) == pytest.approx(kappa / 2)
        assert s_avoid(2 * dR, a, dR, kappa) == pytest.approx(eps)
        assert s_avoid(0.0, a, dR, kappa) == pytest.approx(kappa - eps)
        # Printed (25) with (27)'s alpha: eps at r_avoid = 0, never at dR_avoid.
        assert _printed_s_avoid(0.0, a, dR, kappa) == pytest.approx(eps)
        assert _printed_s_avoid(dR, a, dR, kappa) != pytest.approx(eps, rel=0.5)
    # No slope can give eps at dR_avoid to a logistic centred on dR_avoid.
    for a in (0.1, 1.0, 100.0):
        assert s_avoid(4.4, a, 4.4, 1.0) == pytest.approx(0.5)


# --- E19: the line field (30) ----------------------------------------------------------------


def test_e19_line_field_pulls_in_from_outside_printed_30_pushes_out_from_inside() -> None:
    f = line(length=20.0, width=2.0, dR_avoid=4.0)
    fp = f.field_params()
    assert f.is_line and f.semi_axes == pytest.approx((10.0, 1.0))
    inside = np.array([[1.0, 0.0], [-3.0, 0.2]])
    outside = np.array([[30.0, 0.0], [0.0, 5.0], [-15.0, -2.0]])
    v_in = line_field(inside, (0.0, 0.0), 0.0, fp)
    v_out = line_field(outside, (0.0, 0.0), 0.0, fp)
    assert np.all(np.linalg.norm(v_in, axis=-1) < 1e-6)  # nothing inside: only repulsion
    np.testing.assert_allclose(v_out, -outward_normal(outside, f.gamma), atol=1e-6)  # pulled in
    # Printed (30): (-S_out) (d_x, d_y), with (13)'s S_out and (2)'s inward gradient
    # (normalised, E11). It pushes robots near the centre outward and does nothing outside.
    def printed_30(p):
        r = elliptic_distance(p, f.gamma)
        s = _printed_s_out(r, f.alpha_out, f.R_star, f.dR_out)
        return -s[:, None] * (-outward_normal(p, f.gamma))

    np.testing.assert_allclose(printed_30(inside), outward_normal(inside, f.gamma), atol=1e-6)
    assert np.all(np.linalg.norm(printed_30(outside), axis=-1) < 1e-6)
    # combined_field(line=True) is line_field plus the repulsion, without N_perp or S_in.
    np.testing.assert_allclose(combined_field(outside, (0.0, 0.0), 0.0, fp, np.empty((0, 2)),
                                              line=True), v_out, atol=0)


# --- E20: Table II's arc ---------------------------------------------------------------------


def test_e20_table_ii_arc_leaves_far_more_than_half_the_perimeter_empty() -> None:
    preset = get_preset("paper-arc")
    f = preset.formation
    assert (f.R_star, f.gamma, f.dR_avoid, preset.n_robots) == (100.0, 1.0, 6.0, 10)
    p = f.perimeter
    assert p == pytest.approx(2 * math.pi * 100)
    # Ten robots spaced dR_avoid, or even 2 dR_avoid (the reach of the repulsion), cover
    # 10 % to 19 % of the circle, not half.
    assert preset.n_robots * f.dR_avoid / p == pytest.approx(0.0955, abs=1e-3)
    assert preset.n_robots * 2 * f.dR_avoid / p < 0.2
    # swarmband keeps Table II's values in the preset. Its proposal for an arc picks
    # dR_avoid = 90 % of half the (29) bound instead.
    prop = propose(10, "arc", R_star=100.0, gamma=1.0)
    assert prop.shape == "arc"
    assert prop.dR_avoid == pytest.approx(0.9 * p / 20)
    assert 10 * prop.dR_avoid / prop.perimeter == pytest.approx(0.45)


# --- E21: "the generated vector from (22)" ----------------------------------------------------


def test_e21_the_robot_command_is_the_vector_of_28() -> None:
    f = _ellipse(heading=0.4, center=(2.0, 1.0))
    fp = f.field_params()
    assert isinstance(alpha_perp(f.dR_out, f.epsilon), float)  # (22) is a number, not a vector
    me = np.array([20.0, 9.0])
    others = np.array([[23.0, 10.0], [18.0, 6.5], [60.0, 60.0]])
    v = robot_velocity(me, others, f, sensing_radius=20.0)
    expected = (formation_field(me[None], f.center, f.heading, fp)[0]
                + pairwise_avoidance(me[None], others[:2], None, fp.alpha_avoid, fp.dR_avoid,
                                     fp.kappa)[0])
    np.testing.assert_allclose(v, expected, atol=1e-12)
    allp = np.vstack([me, others])
    np.testing.assert_allclose(swarm_velocity(allp, f, sensing_radius=20.0)[0], v, atol=1e-12)


# --- E22: Table IV's "Ellipse" ----------------------------------------------------------------


def test_e22_table_iv_ellipse_row_is_a_circle() -> None:
    preset = get_preset("field-ellipse")
    f = preset.formation
    assert (f.shape, f.R_star, f.gamma, f.dR_in, f.dR_out, f.dR_avoid, preset.n_robots) == (
        "ellipse", 7.0, 1.0, 4.0, 4.0, 5.0, 4)
    assert f.semi_axes == (7.0, 7.0)
    ang = np.linspace(0, 2 * np.pi, 9)
    np.testing.assert_allclose(f.r(7.0 * np.stack([np.cos(ang), np.sin(ang)], -1)), 7.0)
    assert f.dR_avoid <= f.dR_avoid_max(preset.n_robots)  # 5 m <= 2 pi 7 / 4 = 11 m


# --- E23: two members at the very same point ----------------------------------------------------


def test_e23_coincident_members_printed_get_no_push_swarmband_separates() -> None:
    f = _ellipse()
    fp = f.field_params()
    p = np.array([[10.0, 3.0], [10.0, 3.0]])
    # Printed (26): S_avoid (p - q) is the zero vector at a zero offset, so the two get the
    # same field at their common point and, stepped together, stay at one point for ever.
    printed = s_avoid(0.0, fp.alpha_avoid, fp.dR_avoid, fp.kappa) * (p[0] - p[1])
    assert np.array_equal(printed, [0.0, 0.0])
    formation_only = formation_field(p, f.center, f.heading, fp)
    assert np.array_equal(formation_only[0], formation_only[1])
    # swarmband: opposite pushes of full strength S_avoid(0), fixed by the pair of ids
    rep = swarm_velocity(p, f) - formation_only
    s0 = float(s_avoid(0.0, fp.alpha_avoid, fp.dR_avoid, fp.kappa))
    np.testing.assert_allclose(np.hypot(*rep.T), [s0, s0], rtol=1e-12)
    np.testing.assert_allclose(rep[0], -rep[1], atol=1e-15)
    moved = p + 0.05 * swarm_velocity(p, f)
    assert np.hypot(*(moved[0] - moved[1])) > 0.05 * s0
    # without ids (one robot's call with no robot_id) a coincident neighbour adds nothing
    np.testing.assert_array_equal(robot_velocity(p[0], p[1:], f), formation_only[0])
