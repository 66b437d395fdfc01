"""Layer 0 (swarmband.fields): hand-computed values from the paper's tables and numerical safety.

Equation numbers (n) are those of Barnes, Fields & Valavanis (2009); E-numbers are those of
docs/errata.md. Every test here runs with warnings turned into errors, so a field function
that overflows, divides by zero or produces NaN internally fails its test.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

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
    from_formation_frame,
    line_field,
    n_perp,
    outward_normal,
    pairwise_avoidance,
    s_avoid,
    s_in,
    s_out,
    sgn,
    sigmoid,
    surface,
    surface_gradient,
    tangent,
    to_formation_frame,
    to_world_frame,
    weight,
)
from swarmband.formations import Formation, get_preset

pytestmark = pytest.mark.filterwarnings("error")

EPS = 0.001
# Table II ellipse: R* = 24, kappa = 1, gamma = 0.5, dR_in = dR_out = 2, dR_avoid = 4.4,
# eps = 0.001.
LN999 = math.log(999.0)  # ln((1 - eps) / eps) for eps = 0.001, = 6.906754778648554
TABLE2_ALPHA_IO = LN999 / 2.0  # (18), (19): 3.453377389324277
TABLE2_ALPHA_PERP = -math.log(EPS) / 4.0  # (22): 1.7269388197455342
TABLE2_ALPHA_AVOID = math.log((1.0 - EPS) / EPS) / 4.4  # (27) with kappa = 1: 1.5697169951473986


def table2_ellipse() -> Formation:
    return Formation(R_star=24.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=4.4, kappa=1.0,
                     epsilon=EPS)


def logistic(z: float) -> float:
    """Reference logistic function, written out independently of the library."""
    return 1.0 / (1.0 + math.exp(-z)) if z >= 0 else math.exp(z) / (1.0 + math.exp(z))


def gauss_kummer_perimeter(a: float, b: float, terms: int = 400) -> float:
    """Reference exact perimeter: pi (a + b) sum_n binom(1/2, n)^2 h^n, h = ((a-b)/(a+b))^2."""
    h = ((a - b) / (a + b)) ** 2
    total, c = 1.0, 1.0
    for n in range(1, terms):
        c *= (0.5 - (n - 1)) / n  # binom(1/2, n)
        total += c * c * h**n
    return math.pi * (a + b) * total


# --- the alphas: (18), (19), (22), (27) -------------------------------------------------------


def test_alpha_in_and_out_table2_values():
    """(18), (19): alpha_in = alpha_out = ln(999)/2 = 3.4534 for dR = 2, eps = 0.001."""
    assert alpha_in(2.0, EPS) == pytest.approx(3.453377389324277, rel=1e-13)
    assert alpha_out(2.0, EPS) == pytest.approx(TABLE2_ALPHA_IO, rel=1e-13)


def test_alpha_in_and_out_scale_inversely_with_band_width():
    """(18), (19): alpha is ln((1-eps)/eps) / dR, so halving dR doubles alpha."""
    assert alpha_in(1.0, 0.01) == pytest.approx(math.log(99.0), rel=1e-13)
    assert alpha_out(4.0, 0.01) == pytest.approx(math.log(99.0) / 4.0, rel=1e-13)


def test_alpha_perp_table2_value():
    """(22): alpha_perp = -ln(0.001)/2^2 = 1.7269 for Table II."""
    assert alpha_perp(2.0, EPS) == pytest.approx(1.7269388197455342, rel=1e-13)


def test_alpha_avoid_table2_value():
    """(27): alpha_avoid = ln((1 - 0.001)/0.001)/4.4 = 1.5697 for Table II's ellipse."""
    assert alpha_avoid(4.4, 1.0, EPS) == pytest.approx(1.5697169951473986, rel=1e-13)


def test_alpha_avoid_uses_kappa():
    """(27): alpha_avoid = ln((kappa - eps)/eps)/dR_avoid, so kappa enters the logarithm."""
    assert alpha_avoid(2.0, 3.0, 0.01) == pytest.approx(math.log(2.99 / 0.01) / 2.0, rel=1e-13)


def test_formation_field_params_match_table2():
    """Table II ellipse: the derived constants are those of (18), (19), (22), (27)."""
    fp = table2_ellipse().field_params()
    assert fp.alpha_in == pytest.approx(TABLE2_ALPHA_IO, rel=1e-13)
    assert fp.alpha_out == pytest.approx(TABLE2_ALPHA_IO, rel=1e-13)
    assert fp.alpha_perp_in == pytest.approx(TABLE2_ALPHA_PERP, rel=1e-13)
    assert fp.alpha_perp_out == pytest.approx(TABLE2_ALPHA_PERP, rel=1e-13)
    assert fp.alpha_avoid == pytest.approx(TABLE2_ALPHA_AVOID, rel=1e-13)
    assert (fp.R_star, fp.gamma, fp.dR_avoid, fp.kappa) == (24.0, 0.5, 4.4, 1.0)


def test_alpha_perp_per_side_for_unequal_band():
    """(22) per side (E5): alpha_perp_in uses dR_in and alpha_perp_out uses dR_out."""
    f = Formation(R_star=10.0, dR_in=1.0, dR_out=3.0, dR_avoid=2.0, epsilon=0.01)
    assert f.alpha_perp_in == pytest.approx(-math.log(0.01) / 1.0, rel=1e-13)
    assert f.alpha_perp_out == pytest.approx(-math.log(0.01) / 9.0, rel=1e-13)


# --- the perimeter and the bound (29) ---------------------------------------------------------


def test_avoid_bound_table2_ellipse_ten_robots():
    """(29) corrected: the Table II ellipse (a = 24, b = 12) with N = 10 gives about 11.62 m."""
    bound = avoid_bound(24.0, 0.5, 10)
    assert bound == pytest.approx(11.62, abs=0.005)
    # pi sqrt(2 (24^2 + 12^2) - 12^2 / 2) / 10 = pi sqrt(1368) / 10, by hand.
    assert bound == pytest.approx(math.pi * math.sqrt(1368.0) / 10.0, rel=1e-14)


def test_avoid_bound_is_perimeter_over_n():
    """(29): the bound is the R* ellipse's perimeter divided by N."""
    for n in (1, 3, 40):
        assert avoid_bound(12.0, 1.0, n) == pytest.approx(2.0 * math.pi * 12.0 / n, rel=1e-14)


def test_perimeter_of_a_circle_is_two_pi_r():
    """(29) corrected and the exact perimeter are both 2 pi R for a = b."""
    assert ellipse_perimeter(12.0, 12.0) == pytest.approx(2.0 * math.pi * 12.0, rel=1e-14)
    assert ellipse_perimeter_exact(12.0, 12.0) == pytest.approx(2.0 * math.pi * 12.0, rel=1e-14)


@pytest.mark.parametrize("ratio", [1.0, 0.9, 0.5, 0.3, 0.1, 0.02])
def test_exact_perimeter_matches_gauss_kummer_series(ratio):
    """ellipse_perimeter_exact = 4 a E(e^2), checked against the Gauss-Kummer series."""
    a = 24.0
    assert ellipse_perimeter_exact(a, ratio * a) == pytest.approx(
        gauss_kummer_perimeter(a, ratio * a), rel=1e-10
    )


def test_exact_perimeter_is_symmetric_in_the_axes():
    """The perimeter does not depend on which semi-axis is the larger one."""
    assert ellipse_perimeter_exact(12.0, 24.0) == ellipse_perimeter_exact(24.0, 12.0)
    assert ellipse_perimeter_exact(24.0, 12.0) == pytest.approx(116.2613786, rel=1e-8)


@pytest.mark.parametrize(
    ("low", "high", "tol"),
    [(0.5, 1.0, 1e-3), (0.2, 0.5, 1e-2), (0.05, 0.2, 3e-2)],
)
def test_perimeter_approximation_within_documented_tolerance(low, high, tol):
    """(29) corrected: within 0.1 % (b/a >= 0.5), 1 % (>= 0.2), 3 % (>= 0.05), and never high."""
    for ratio in np.linspace(low, high, 101):
        for a in (0.5, 24.0, 1e4):
            approx = ellipse_perimeter(a, ratio * a)
            exact = ellipse_perimeter_exact(a, ratio * a)
            assert abs(approx / exact - 1.0) <= tol
            assert approx <= exact * (1.0 + 1e-14)


def test_perimeter_table2_ellipse_close_to_exact():
    """(29) corrected for a = 24, b = 12: 116.196 m against the exact 116.261 m."""
    assert ellipse_perimeter(24.0, 12.0) == pytest.approx(116.19646647, rel=1e-9)
    assert ellipse_perimeter(24.0, 12.0) == pytest.approx(
        ellipse_perimeter_exact(24.0, 12.0), rel=1e-3
    )


# --- frame and distance: (3), (15), (16), (8) -------------------------------------------------


def test_formation_frame_is_inverse_rotation():
    """(3) corrected (E2): a point ahead along heading phi has formation x > 0 and y = 0."""
    phi = 0.7
    c = np.array([3.0, -2.0])
    p = c + 5.0 * np.array([math.cos(phi), math.sin(phi)])
    pf = to_formation_frame(p[None, :], c, phi)
    np.testing.assert_allclose(pf, [[5.0, 0.0]], atol=1e-14)
    left = c + 2.0 * np.array([-math.sin(phi), math.cos(phi)])
    np.testing.assert_allclose(to_formation_frame(left[None, :], c, phi), [[0.0, 2.0]], atol=1e-14)


def test_world_frame_inverts_formation_frame():
    """(3): rotating to the formation frame and back gives the original offsets."""
    rng = np.random.default_rng(1)
    p = rng.normal(size=(20, 2)) * 10
    phi = rng.uniform(-4, 4, size=20)
    back = to_world_frame(to_formation_frame(p, [0.0, 0.0], phi), phi)
    np.testing.assert_allclose(back, p, atol=1e-12)


def test_from_formation_frame_inverts_the_formation_frame():
    """(3) corrected (E2), and (5)'s surface placement: a world point taken to a frame at c
    turned by phi and placed back is where it was, per row and for one frame."""
    rng = np.random.default_rng(2)
    p = rng.normal(size=(20, 2)) * 10
    c = rng.normal(size=(20, 2)) * 5
    phi = rng.uniform(-4, 4, size=20)
    back = from_formation_frame(to_formation_frame(p, c, phi), c, phi)
    np.testing.assert_allclose(back, p, atol=1e-12)
    # An offset ahead along the heading lands ahead of the centre.
    ahead = from_formation_frame([2.0, 0.0], [1.0, 1.0], math.pi / 2)
    np.testing.assert_allclose(ahead, [1.0, 3.0], atol=1e-14)


def test_elliptic_distance_semi_axes():
    """(16) corrected (E1): r = R* at (A, 0) and (0, B) with A = R*, B = gamma R*."""
    pf = np.array([[24.0, 0.0], [0.0, 12.0], [-24.0, 0.0], [0.0, -12.0]])
    np.testing.assert_allclose(elliptic_distance(pf, 0.5), [24.0] * 4, rtol=1e-15)
    theta = np.linspace(0, 2 * np.pi, 37)
    ring = np.stack([24.0 * np.cos(theta), 12.0 * np.sin(theta)], axis=-1)
    np.testing.assert_allclose(elliptic_distance(ring, 0.5), 24.0, rtol=1e-14)
    assert elliptic_distance(np.array([[3.0, 4.0]]), 1.0)[0] == 5.0


def test_outward_normal_is_unit_and_along_grad_r():
    """(8)-(9) corrected (E11): n = grad r / |grad r|, checked against central differences."""
    rng = np.random.default_rng(2)
    pf = rng.uniform(-30, 30, size=(50, 2))
    g = 0.5
    n = outward_normal(pf, g)
    np.testing.assert_allclose(np.hypot(n[:, 0], n[:, 1]), 1.0, rtol=1e-14)
    hx, hy = np.array([1e-6, 0.0]), np.array([0.0, 1e-6])
    gx = (elliptic_distance(pf + hx, g) - elliptic_distance(pf - hx, g)) / 2e-6
    gy = (elliptic_distance(pf + hy, g) - elliptic_distance(pf - hy, g)) / 2e-6
    grad = np.stack([gx, gy], axis=-1)
    grad /= np.hypot(grad[:, 0], grad[:, 1])[:, None]
    np.testing.assert_allclose(n, grad, atol=1e-7)


def test_outward_normal_is_opposite_of_surface_gradient():
    """(2): the hill's gradient G+ points to the centre, so n is its normalised negative."""
    pf = np.array([[5.0, 1.0], [-3.0, 2.0], [0.5, -7.0]])
    d = surface_gradient(pf, 0.01, 0.5)
    d /= np.hypot(d[:, 0], d[:, 1])[:, None]
    np.testing.assert_allclose(outward_normal(pf, 0.5), -d, atol=1e-14)


def test_surface_is_hill_with_corrected_gamma():
    """(1) with E1: f = exp(-alpha r^2), 1 at the centre, exp(-alpha R*^2) on the R* ellipse."""
    pf = np.array([[0.0, 0.0], [24.0, 0.0], [0.0, 12.0]])
    np.testing.assert_allclose(surface(pf, 0.001, 0.5), [1.0, math.exp(-0.576), math.exp(-0.576)],
                               rtol=1e-14)


def test_outward_normal_zero_at_centre():
    """(8): at the centre itself the direction is the zero vector."""
    n = outward_normal(np.array([[0.0, 0.0]]), 0.5)
    assert np.array_equal(n, [[0.0, 0.0]])


def test_tangent_perpendicular_to_normal_and_counter_clockwise():
    """E4: t = n turned by +90 degrees, so t . n = 0, |t| = 1 and n x t = +1."""
    rng = np.random.default_rng(3)
    n = outward_normal(rng.uniform(-10, 10, size=(100, 2)), 0.3)
    t = tangent(n)
    np.testing.assert_allclose(np.sum(t * n, axis=1), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.hypot(t[:, 0], t[:, 1]), 1.0, rtol=1e-14)
    np.testing.assert_allclose(n[:, 0] * t[:, 1] - n[:, 1] * t[:, 0], 1.0, rtol=1e-14)
    np.testing.assert_allclose(tangent(np.array([[1.0, 0.0]])), [[0.0, 1.0]])


# --- limiting functions: (12)-(14), (17), (20), (21) ------------------------------------------


@pytest.mark.parametrize(("dR_in", "dR_out", "eps"), [(2.0, 2.0, 1e-3), (1.0, 3.0, 1e-3),
                                                     (0.5, 7.0, 0.1), (4.0, 0.25, 1e-9)])
def test_s_in_and_s_out_equal_epsilon_at_R_star(dR_in, dR_out, eps):
    """(12), (13) with (18), (19), as the text says (E3): S_in(R*) = S_out(R*) = eps."""
    R = 24.0
    assert s_in(R, alpha_in(dR_in, eps), R, dR_in) == pytest.approx(eps, rel=1e-12)
    assert s_out(R, alpha_out(dR_out, eps), R, dR_out) == pytest.approx(eps, rel=1e-12)


def test_s_in_and_s_out_half_at_band_edges():
    """(12), (13): S_in is 1/2 at R_in = R* - dR_in and S_out is 1/2 at R_out = R* + dR_out."""
    assert s_in(22.0, TABLE2_ALPHA_IO, 24.0, 2.0) == pytest.approx(0.5, abs=1e-15)
    assert s_out(27.0, 1.2, 24.0, 3.0) == pytest.approx(0.5, abs=1e-15)


def test_s_in_dies_out_and_s_out_grows_with_distance():
    """(12), (13) as the text reads: S_in near 1 at the centre, S_out near 1 far away."""
    r = np.array([16.0, 20.0, 22.0, 24.0, 26.0, 32.0])
    si = s_in(r, TABLE2_ALPHA_IO, 24.0, 2.0)
    so = s_out(r, TABLE2_ALPHA_IO, 24.0, 2.0)
    assert np.all(np.diff(si) < 0) and np.all(np.diff(so) > 0)
    assert s_in(0.0, TABLE2_ALPHA_IO, 24.0, 2.0) == pytest.approx(1.0, abs=1e-12)
    assert s_out(0.0, TABLE2_ALPHA_IO, 24.0, 2.0) == pytest.approx(0.0, abs=1e-12)
    assert s_out(100.0, TABLE2_ALPHA_IO, 24.0, 2.0) == pytest.approx(1.0, abs=1e-12)
    assert s_in(100.0, TABLE2_ALPHA_IO, 24.0, 2.0) == pytest.approx(0.0, abs=1e-12)
    # by hand: S_in(20) = 1 / (1 + exp(3.4534 (20 - 22)))
    assert si[1] == pytest.approx(logistic(-TABLE2_ALPHA_IO * (20.0 - 22.0)), rel=1e-14)


@pytest.mark.parametrize(("dR_in", "dR_out", "eps"), [(2.0, 2.0, 1e-3), (1.0, 3.0, 1e-3),
                                                     (0.5, 7.0, 0.3)])
def test_weight_zero_at_R_star_positive_inside_negative_outside(dR_in, dR_out, eps):
    """(17) and the Appendix: W(R*) = 0, W > 0 for r < R*, W < 0 for r > R*."""
    R = 24.0
    ai, ao = alpha_in(dR_in, eps), alpha_out(dR_out, eps)
    assert abs(weight(R, ai, ao, R, dR_in, dR_out)) <= 1e-12 * eps
    inside = np.linspace(0.0, R * (1 - 1e-6), 200)
    outside = np.linspace(R * (1 + 1e-6), 10 * R, 200)
    assert np.all(weight(inside, ai, ao, R, dR_in, dR_out) > 0)
    assert np.all(weight(outside, ai, ao, R, dR_in, dR_out) < 0)
    # decreasing everywhere, strictly so across the band where the sigmoids are not saturated
    assert np.all(np.diff(weight(np.linspace(0, 3 * R, 300), ai, ao, R, dR_in, dR_out)) <= 0)
    band = np.linspace(R - dR_in, R + dR_out, 300)
    assert np.all(np.diff(weight(band, ai, ao, R, dR_in, dR_out)) < 0)


def test_weight_hand_value_table2():
    """(17): W(22) = S_in(22) - S_out(22) = 1/2 - 1/(1 + exp(4 alpha)) for Table II."""
    expected = 0.5 - logistic(TABLE2_ALPHA_IO * (22.0 - 26.0))
    assert weight(22.0, TABLE2_ALPHA_IO, TABLE2_ALPHA_IO, 24.0, 2.0, 2.0) == pytest.approx(
        expected, rel=1e-14
    )
    assert expected == pytest.approx(0.5 - 1e-6 / 1.000001, rel=1e-6)  # exp(-4 alpha) ~ 1e-6


@pytest.mark.parametrize(("dR_in", "dR_out"), [(2.0, 2.0), (1.0, 3.0), (5.0, 0.5)])
def test_n_perp_epsilon_at_both_band_edges(dR_in, dR_out):
    """(20), (22) per side (E5): N_perp(R_in) = N_perp(R_out) = eps, N_perp(R*) = 1."""
    R, eps = 24.0, EPS
    a_in, a_out = alpha_perp(dR_in, eps), alpha_perp(dR_out, eps)
    assert n_perp(R - dR_in, R, a_in, a_out) == pytest.approx(eps, rel=1e-12)
    assert n_perp(R + dR_out, R, a_in, a_out) == pytest.approx(eps, rel=1e-12)
    assert n_perp(R, R, a_in, a_out) == 1.0
    r = np.linspace(R - dR_in, R + dR_out, 101)
    vals = n_perp(r, R, a_in, a_out)
    assert np.all((vals >= eps * (1 - 1e-12)) & (vals <= 1.0))


def test_sgn_signs_and_printed_form():
    """(21): SGN = 1 - 2/(1 + exp(-a y)): negative above the x-axis, positive below, 0 on it."""
    y = np.array([-50.0, -1.0, -1e-9, 0.0, 1e-9, 1.0, 50.0])
    s = sgn(y, TABLE2_ALPHA_PERP)
    assert np.all(s[:3] > 0) and s[3] == 0.0 and np.all(s[4:] < 0)
    printed = [1.0 - 2.0 * logistic(TABLE2_ALPHA_PERP * v) for v in y]
    np.testing.assert_allclose(s, printed, rtol=1e-9, atol=1e-15)
    assert np.all(np.abs(s) <= 1.0)
    np.testing.assert_allclose(sgn(-y, TABLE2_ALPHA_PERP), -s, rtol=0, atol=0)


def test_sigmoid_has_no_overflow_at_extremes():
    """The logistic of (12), (13), (25) is 0 and 1 at the float range's ends, without warnings."""
    z = np.array([-1e308, -800.0, 0.0, 800.0, 1e308])
    np.testing.assert_array_equal(sigmoid(z), [0.0, 0.0, 0.5, 1.0, 1.0])


# --- repulsion: (24)-(27), corrected ----------------------------------------------------------


def test_s_avoid_half_kappa_at_dR_avoid_and_epsilon_at_twice():
    """(25), (27) corrected (E6): S_avoid(dR_avoid) = kappa/2, S_avoid(2 dR_avoid) = eps."""
    for kappa in (1.0, 0.01, 5.0):
        a = alpha_avoid(4.4, kappa, EPS)
        assert s_avoid(4.4, a, 4.4, kappa) == pytest.approx(kappa / 2, rel=1e-14)
        assert s_avoid(8.8, a, 4.4, kappa) == pytest.approx(EPS, rel=1e-12)
        assert s_avoid(0.0, a, 4.4, kappa) == pytest.approx(kappa - EPS, rel=1e-9)


def test_s_avoid_strictly_decreasing_with_distance():
    """(25) corrected (E6): repulsion is strongest at contact and dies out with distance."""
    r = np.linspace(0.0, 20.0, 400)
    w = s_avoid(r, TABLE2_ALPHA_AVOID, 4.4, 1.0)
    assert np.all(np.diff(w) < 0)
    assert np.all((w > 0) & (w < 1.0))


def test_pairwise_avoidance_direction_and_magnitude():
    """(26) corrected (E7): S_avoid(r) unit(p - q), weighted once, summed over neighbours."""
    p = np.array([[0.0, 0.0]])
    q = np.array([[3.0, 4.0], [-2.0, 0.0]])
    v = pairwise_avoidance(p, q, None, TABLE2_ALPHA_AVOID, 4.4, 1.0)
    w5 = logistic(-TABLE2_ALPHA_AVOID * (5.0 - 4.4))
    w2 = logistic(-TABLE2_ALPHA_AVOID * (2.0 - 4.4))
    expected = w5 * np.array([-0.6, -0.8]) + w2 * np.array([1.0, 0.0])
    np.testing.assert_allclose(v, [expected], rtol=1e-13)


def test_pairwise_avoidance_mask_excludes_unsensed():
    """(28): only the neighbours a robot senses (mask True) repel it."""
    p = np.array([[0.0, 0.0], [1.0, 0.0]])
    q = np.array([[0.0, 0.0], [1.0, 0.0]])
    mask = np.array([[False, False], [True, False]])
    v = pairwise_avoidance(p, q, mask, TABLE2_ALPHA_AVOID, 4.4, 1.0)
    assert np.array_equal(v[0], [0.0, 0.0])
    assert v[1, 0] == pytest.approx(logistic(-TABLE2_ALPHA_AVOID * (1.0 - 4.4)), rel=1e-14)
    assert v[1, 1] == 0.0


# --- combined fields: (23), (28), (30) --------------------------------------------------------


def test_formation_field_on_x_axis_is_pure_weight_times_normal():
    """(23): on the x-axis SGN = 0, so v = W(r) n; at (30, 0) of Table II that is W(30) (1, 0)."""
    fp = table2_ellipse().field_params()
    v = formation_field(np.array([[30.0, 0.0], [10.0, 0.0]]), [0.0, 0.0], 0.0, fp)
    w30 = logistic(-TABLE2_ALPHA_IO * 8.0) - logistic(TABLE2_ALPHA_IO * 4.0)
    w10 = logistic(TABLE2_ALPHA_IO * 12.0) - logistic(-TABLE2_ALPHA_IO * 16.0)
    np.testing.assert_allclose(v, [[w30, 0.0], [w10, 0.0]], rtol=1e-13, atol=1e-300)


def test_formation_field_top_of_ellipse_flows_to_front():
    """(23) with E4, E8: at (0, B) on R*, W = 0, N_perp = 1, v = SGN(B) t = (tanh(a B/2), 0)."""
    fp = table2_ellipse().field_params()
    v = formation_field(np.array([[0.0, 12.0], [0.0, -12.0]]), [0.0, 0.0], 0.0, fp)
    speed = math.tanh(TABLE2_ALPHA_PERP * 12.0 / 2.0)
    np.testing.assert_allclose(v, [[speed, 0.0], [speed, 0.0]], atol=1e-14)
    back = formation_field(np.array([[0.0, 12.0]]), [0.0, 0.0], 0.0, fp, flow=-1.0)
    np.testing.assert_allclose(back, [[-speed, 0.0]], atol=1e-14)
    off = formation_field(np.array([[0.0, 12.0]]), [0.0, 0.0], 0.0, fp, perp=0.0)
    np.testing.assert_allclose(off, [[0.0, 0.0]], atol=1e-14)


def test_formation_field_rotated_heading():
    """(3) corrected (E2): heading pi/2 turns the formation's x-axis onto the world y-axis."""
    fp = table2_ellipse().field_params()
    c = np.array([100.0, -50.0])
    v = formation_field(c + np.array([[0.0, 30.0]]), c, math.pi / 2, fp)
    w30 = logistic(-TABLE2_ALPHA_IO * 8.0) - logistic(TABLE2_ALPHA_IO * 4.0)
    np.testing.assert_allclose(v, [[0.0, w30]], atol=1e-12)


def test_line_field_is_minus_s_out_times_normal():
    """(30): the line field is -S_out(r) n, with no S_in and no N_perp term."""
    fp = table2_ellipse().field_params()
    pts = np.array([[30.0, 0.0], [0.0, 5.0], [0.0, 20.0]])
    v = line_field(pts, [0.0, 0.0], 0.0, fp)
    expected = np.array([
        [-logistic(TABLE2_ALPHA_IO * (30.0 - 26.0)), 0.0],
        [0.0, -logistic(TABLE2_ALPHA_IO * (10.0 - 26.0))],
        [0.0, -logistic(TABLE2_ALPHA_IO * (40.0 - 26.0))],
    ])
    np.testing.assert_allclose(v, expected, rtol=1e-13)


def test_combined_field_adds_repulsion_once():
    """(28) corrected (E7): formation field plus sum_j S_avoid(r_ij) unit(p_i - q_j)."""
    fp = table2_ellipse().field_params()
    p = np.array([[0.0, 12.0]])
    q = np.array([[2.0, 12.0]])
    v = combined_field(p, [0.0, 0.0], 0.0, fp, q)
    base = formation_field(p, [0.0, 0.0], 0.0, fp)
    push = logistic(-TABLE2_ALPHA_AVOID * (2.0 - 4.4))
    np.testing.assert_allclose(v, base + np.array([[-push, 0.0]]), rtol=1e-13)


def test_combined_field_line_switch_uses_30():
    """(30): combined_field(line=True) is the line field plus the same repulsion."""
    fp = table2_ellipse().field_params()
    p = np.array([[5.0, 1.0]])
    q = np.array([[6.0, 1.0]])
    v = combined_field(p, [0.0, 0.0], 0.0, fp, q, line=True)
    expected = line_field(p, [0.0, 0.0], 0.0, fp) + pairwise_avoidance(
        p, q, None, fp.alpha_avoid, fp.dR_avoid, fp.kappa)
    np.testing.assert_allclose(v, expected, rtol=1e-14)
    assert v[0, 0] < -0.3  # pushed away from the neighbour, not outwards by S_in


# --- numerical safety -------------------------------------------------------------------------


def all_fields(p, c, heading, fp, q=None):
    """Every field function at once, for the numerical-safety checks."""
    q = p if q is None else q
    return np.concatenate([
        formation_field(p, c, heading, fp),
        formation_field(p, c, heading, fp, perp=0.0, flow=-1.0),
        line_field(p, c, heading, fp),
        combined_field(p, c, heading, fp, q),
        combined_field(p, c, heading, fp, q, line=True),
    ])


def test_robot_exactly_at_centre_gets_zero_formation_vector():
    """(8): at the centre no direction exists; the vector is zero and finite, no warnings."""
    fp = table2_ellipse().field_params()
    c = np.array([7.0, -3.0])
    v = formation_field(c[None, :], c, 0.4, fp)
    assert np.array_equal(v, [[0.0, 0.0]])
    assert np.all(np.isfinite(all_fields(c[None, :], c, 0.4, fp)))
    # a neighbour still pushes it off the centre
    v2 = combined_field(c[None, :], c, 0.4, fp, c[None, :] + [[1.0, 0.0]])
    assert v2[0, 0] < 0 and np.isfinite(v2).all()


def test_two_robots_at_the_same_point_stay_finite():
    """(26) corrected: two members at one point have no direction; they contribute nothing."""
    fp = table2_ellipse().field_params()
    p = np.array([[5.0, 5.0], [5.0, 5.0]])
    v = combined_field(p, [0.0, 0.0], 0.0, fp, p)
    np.testing.assert_array_equal(v, formation_field(p, [0.0, 0.0], 0.0, fp))
    rep = pairwise_avoidance(p, p, None, fp.alpha_avoid, fp.dR_avoid, fp.kappa)
    assert np.array_equal(rep, np.zeros((2, 2)))


@pytest.mark.parametrize("sep", [5e-324, 1e-310])
def test_subnormal_separation_gives_finite_repulsion(sep):
    """(26) corrected: two members a subnormal distance apart repel with |v| = S_avoid(0)."""
    fp = table2_ellipse().field_params()
    v = pairwise_avoidance(np.array([[sep, sep]]), np.array([[0.0, 0.0]]), None, fp.alpha_avoid,
                           fp.dR_avoid, fp.kappa)
    assert np.all(np.isfinite(v))
    assert np.hypot(*v[0]) == pytest.approx(s_avoid(0.0, fp.alpha_avoid, fp.dR_avoid, fp.kappa))


def test_utm_scale_coordinates_match_local_coordinates():
    """hypot-based (16): centre and robots at UTM northings of 1e7 m give the local field."""
    fp = table2_ellipse().field_params()
    c = np.array([512345.678, 9_999_876.543])
    offsets = np.array([[24.0, 0.0], [0.0, 12.0], [-10.0, 3.0], [30.0, -20.0], [0.1, 0.05]])
    v_utm = all_fields(c + offsets, c, 0.3, fp)
    v_loc = all_fields(offsets, [0.0, 0.0], 0.3, fp)
    np.testing.assert_allclose(v_utm, v_loc, atol=1e-7)


def test_robot_1e7_m_from_centre_is_pulled_straight_in():
    """(23): a robot 1e7 m away (centre at a UTM northing) is pulled in with |v| = 1."""
    fp = table2_ellipse().field_params()
    c = np.array([500000.0, 1e7])
    for off in ([1e7, 0.0], [0.0, -1e7], [-7e6, 7e6]):
        p = c + np.array([off])
        vs = all_fields(p, c, 1.1, fp)
        assert np.all(np.isfinite(vs))
        v = formation_field(p, c, 1.1, fp)
        assert np.dot(v[0], off) < 0
        assert np.hypot(*v[0]) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("scale", [1e12, 1e50, 1e100, 1e150])
def test_huge_coordinates_give_finite_inward_vectors(scale):
    """(23), (30): robots at 1e12 .. 1e150 m give finite, inward vectors without warnings."""
    fp = table2_ellipse().field_params()
    p = scale * np.array([[1.0, 0.3], [-0.2, -1.0]])
    vs = all_fields(p, [0.0, 0.0], 0.9, fp)
    assert np.all(np.isfinite(vs))
    v = formation_field(p, [0.0, 0.0], 0.9, fp)
    assert np.all(np.sum(v * p, axis=1) < 0)


@pytest.mark.parametrize("scale", [1e200, 1e300])
def test_astronomical_coordinates_give_no_warnings(scale):
    """(20): N_perp far beyond the band should underflow to 0 quietly, not overflow."""
    fp = table2_ellipse().field_params()
    p = scale * np.array([[1.0, 0.3]])
    v = formation_field(p, [0.0, 0.0], 0.9, fp)
    assert np.all(np.isfinite(v))


@pytest.mark.parametrize("tiny", [1e-12, 1e-150, 1e-300])
def test_tiny_offsets_from_centre_point_outward(tiny):
    """(8), (23): a robot a subnormal distance off the centre is pushed out, |v| about 1."""
    fp = table2_ellipse().field_params()
    c = np.array([0.0, 0.0])
    p = np.array([[tiny, 0.0], [0.0, -tiny], [tiny, tiny]])
    assert np.all(np.isfinite(all_fields(p, c, 0.0, fp, q=np.array([[1.0, 1.0]]))))
    v = formation_field(p, c, 0.0, fp)
    assert np.all(np.sum(v * p, axis=1) > 0)
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), 1.0, atol=1e-6)


def test_subnormal_offset_from_centre_is_finite_and_outward():
    """(8): a robot 5e-324 m off the centre still gets a finite, outward vector."""
    fp = table2_ellipse().field_params()
    p = np.array([[5e-324, 0.0], [0.0, -5e-324], [5e-324, 5e-324]])
    v = formation_field(p, [0.0, 0.0], 0.0, fp)
    assert np.all(np.isfinite(v))
    assert np.all(np.sum(np.sign(v) * np.sign(p), axis=1) > 0)


def test_outward_normal_unit_for_subnormal_offset():
    """(8): n is a unit vector along (x, y/gamma^2) even a subnormal distance off the centre."""
    n = outward_normal(np.array([[5e-324, 5e-324]]), 0.5)
    np.testing.assert_allclose(n, [[1.0 / math.sqrt(17.0), 4.0 / math.sqrt(17.0)]], rtol=1e-6)


@pytest.mark.parametrize(
    "kw",
    [
        dict(R_star=1e-6, dR_in=1e-7, dR_out=1e-7, dR_avoid=1e-7),
        dict(R_star=1e6, dR_in=1e5, dR_out=1e5, dR_avoid=1e5),
        dict(R_star=1e9, dR_in=1.0, dR_out=1.0, dR_avoid=1.0),
        dict(R_star=10.0, dR_in=1.0, dR_out=1.0, dR_avoid=1.0, epsilon=1e-15),
        dict(R_star=10.0, dR_in=1.0, dR_out=1.0, dR_avoid=1.0, epsilon=0.4999),
        dict(R_star=10.0, dR_in=1.0, dR_out=1.0, dR_avoid=1.0, kappa=1e6),
        dict(R_star=10.0, dR_in=1.0, dR_out=1.0, dR_avoid=1.0, kappa=0.00201),
        dict(R_star=10.0, gamma=1e-3, dR_in=1.0, dR_out=1.0, dR_avoid=1.0),
        dict(R_star=10.0, gamma=1e3, dR_in=1.0, dR_out=1.0, dR_avoid=1.0),
    ],
)
def test_extreme_but_valid_parameters_give_finite_fields(kw):
    """(18)-(27): tiny and huge R*, eps, kappa, gamma give finite fields without warnings."""
    f = Formation(**kw)
    fp = f.field_params()
    assert all(math.isfinite(x) for x in fp)
    R = f.R_star
    c = np.array([3.0e5, 5.0e6])
    pts = c + np.array([[0.0, 0.0], [R, 0.0], [0.5 * R, 0.01 * R], [3 * R, -2 * R],
                        [1e7, 1e7], [R * 1e-9, 0.0], [0.0, f.gamma * R]])
    assert np.all(np.isfinite(all_fields(pts, c, 0.2, fp)))


def test_tiny_band_width_is_rejected_or_handled():
    """(22): a positive dR that Formation accepts must give finite field parameters."""
    try:
        f = Formation(R_star=1.0, dR_in=1e-170, dR_out=1.0, dR_avoid=1.0)
    except ValueError:
        return  # rejected with a ValueError at validation: acceptable
    fp = f.field_params()
    v = formation_field(np.array([[1.0, 0.0], [0.5, 0.1]]), [0.0, 0.0], 0.0, fp)
    assert np.all(np.isfinite(v))


def test_subnormal_epsilon_is_rejected_or_handled():
    """(18): an epsilon that Formation accepts must give finite alphas and fields."""
    try:
        f = Formation(R_star=1.0, dR_in=0.1, dR_out=0.1, dR_avoid=0.1, epsilon=1e-320)
    except ValueError:
        return
    fp = f.field_params()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v = formation_field(np.array([[0.9, 0.0], [1.0, 0.0]]), [0.0, 0.0], 0.0, fp)
    assert np.all(np.isfinite(v))


@pytest.mark.parametrize("gamma", [1e-160, 1e-200, 1e200])
def test_extreme_gamma_is_rejected_or_handled(gamma):
    """(16), (8): a gamma that Formation accepts gives finite vectors without warnings."""
    try:
        f = Formation(R_star=10.0, gamma=gamma, dR_in=1.0, dR_out=1.0, dR_avoid=1.0)
    except ValueError:
        return  # rejected at validation: acceptable
    p = np.array([[1.0, 1.0], [12.0, 0.0], [0.0, 5.0]])
    v = all_fields(p, [0.0, 0.0], 0.0, f.field_params())
    assert np.all(np.isfinite(v))


def test_preset_fields_are_finite_on_a_grid():
    """(23), (28), (30) for every paper preset: finite on a grid including the centre."""
    for name in ("paper-ellipse", "paper-circle", "paper-arc", "paper-influx", "field-ellipse",
                 "field-line"):
        fp = get_preset(name).formation.field_params()
        xs = np.linspace(-250.0, 250.0, 41)
        grid = np.stack(np.meshgrid(xs, xs), axis=-1).reshape(-1, 2)
        assert np.all(np.isfinite(all_fields(grid, [0.0, 0.0], 0.0, fp, q=grid[:50])))


def test_pairwise_avoidance_ids_tell_a_coincident_member_from_the_robot_itself():
    """E23: with ids, an entry at the robot's position with another id pushes S_avoid(0)
    along tie_direction; the entry with the robot's own id is the robot itself."""
    from swarmband.fields import tie_direction

    fp = table2_ellipse().field_params()
    args = (fp.alpha_avoid, fp.dR_avoid, fp.kappa)
    p = np.array([[5.0, 5.0], [5.0, 5.0]])
    s0 = s_avoid(0.0, *args)
    v = pairwise_avoidance(p, p, None, *args, p_ids=[3, 8], q_ids=[3, 8])
    np.testing.assert_allclose(v, s0 * np.stack([tie_direction(3, 8), tie_direction(8, 3)]))
    np.testing.assert_array_equal(v[0], -v[1])
    # per-robot parameters: each robot's own S_avoid(0)
    kap = np.array([1.0, 2.0])
    w = pairwise_avoidance(p, p, None, fp.alpha_avoid, fp.dR_avoid, kap, p_ids=[3, 8],
                           q_ids=[3, 8])
    np.testing.assert_allclose(np.hypot(*w.T), s_avoid(0.0, fp.alpha_avoid, fp.dR_avoid, kap))
    with pytest.raises(ValueError, match="both p_ids and q_ids or neither"):
        pairwise_avoidance(p, p, None, *args, p_ids=[3, 8])
    with pytest.raises(ValueError, match=r"ids must have shape \[2\]"):
        pairwise_avoidance(p, p, None, *args, p_ids=[3], q_ids=[3, 8])
