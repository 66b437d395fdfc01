"""Layer 1 (swarmband.formations): validation, presets (Tables II-IV), selection (Section IV)."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest

from swarmband.fields import ellipse_perimeter
from swarmband.formations import (
    PRESETS,
    DispersionWarning,
    Formation,
    arc,
    check_dispersion,
    circle,
    ellipse,
    get_preset,
    line,
    propose,
)

BASE = dict(R_star=24.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=4.4, kappa=1.0, epsilon=0.001)
NAN, INF = float("nan"), float("inf")


def make(**changes) -> Formation:
    return Formation(**{**BASE, **changes})


# --- validation -------------------------------------------------------------------------------

INVALID = [
    # (changes, parameter, value as printed, text of the allowed range)
    (dict(epsilon=0.5), "epsilon", "0.5", "(0, 0.5)"),
    (dict(epsilon=0.0), "epsilon", "0.0", "(0, 0.5)"),
    (dict(epsilon=-0.01), "epsilon", "-0.01", "(0, 0.5)"),
    (dict(epsilon=0.7), "epsilon", "0.7", "(0, 0.5)"),
    (dict(epsilon=NAN), "epsilon", "nan", "(0, 0.5)"),
    (dict(kappa=0.002), "kappa", "0.002", "2 * epsilon"),
    (dict(kappa=0.001), "kappa", "0.001", "2 * epsilon"),
    (dict(kappa=0.0), "kappa", "0.0", "> 0"),
    (dict(kappa=INF), "kappa", "inf", "> 0"),
    (dict(R_star=0.0), "R_star", "0.0", "> 0"),
    (dict(R_star=-24.0), "R_star", "-24.0", "> 0"),
    (dict(R_star=NAN), "R_star", "nan", "> 0"),
    (dict(R_star=INF), "R_star", "inf", "> 0"),
    (dict(gamma=0.0), "gamma", "0.0", "> 0"),
    (dict(gamma=-0.5), "gamma", "-0.5", "> 0"),
    (dict(gamma=INF), "gamma", "inf", "> 0"),
    (dict(dR_in=0.0), "dR_in", "0.0", "> 0"),
    (dict(dR_in=-1.0), "dR_in", "-1.0", "> 0"),
    (dict(dR_out=0.0), "dR_out", "0.0", "> 0"),
    (dict(dR_out=NAN), "dR_out", "nan", "> 0"),
    (dict(dR_avoid=0.0), "dR_avoid", "0.0", "> 0"),
    (dict(dR_avoid=-4.4), "dR_avoid", "-4.4", "> 0"),
    (dict(dR_avoid=INF), "dR_avoid", "inf", "> 0"),
    (dict(heading=INF), "heading", "inf", "finite"),
    (dict(heading=NAN), "heading", "nan", "finite"),
    (dict(dR_in=24.0), "dR_in", "24.0", "< R_star"),
    (dict(dR_in=30.0), "dR_in", "30.0", "< R_star"),
    (dict(shape="circle", gamma=0.5), "gamma", "0.5", "must be 1"),
]


@pytest.mark.parametrize(("changes", "name", "value", "allowed"), INVALID,
                         ids=[f"{c}" for c, *_ in INVALID])
def test_invalid_parameter_names_itself_value_and_range(changes, name, value, allowed):
    """Table I: an out-of-range value raises ValueError naming it, its value and its range."""
    with pytest.raises(ValueError) as excinfo:
        make(**changes)
    msg = str(excinfo.value)
    assert f"{name} = {value}" in msg
    assert allowed in msg


@pytest.mark.parametrize("center", [(NAN, 0.0), (0.0, INF), (-INF, 1.0)])
def test_non_finite_center_is_rejected(center):
    """(1): the centre (x_c, y_c) must be two finite numbers; the message shows it."""
    with pytest.raises(ValueError, match=r"center = \[.*\] is not allowed: must be two finite"):
        make(center=center)


def test_unknown_keyword_is_an_error_naming_it():
    """Unknown configuration keys are errors, never silently ignored."""
    with pytest.raises(ValueError) as excinfo:
        make(R_Star=30.0)
    assert "R_Star" in str(excinfo.value)


def test_unknown_keyword_message_shows_its_value():
    """An unknown key's message names its value too, wherever the key sits among the others."""
    with pytest.raises(ValueError) as excinfo:
        Formation(R_star=24.0, Foo=123.456, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=4.4,
                  kappa=1.0, epsilon=0.001)
    assert "Foo" in str(excinfo.value) and "123.456" in str(excinfo.value)


def test_unknown_keyword_message_lists_the_known_parameters():
    """An unknown key's message should say what is allowed: the known parameter names."""
    with pytest.raises(ValueError) as excinfo:
        make(R_Star=30.0)
    assert "R_star" in str(excinfo.value) and "dR_avoid" in str(excinfo.value)


def test_unknown_shape_is_rejected():
    """Section IV shapes only: ellipse, circle, arc, line, leader_follower_line."""
    with pytest.raises(ValueError, match="ellipse"):
        make(shape="hexagon")


def test_valid_boundaries_are_accepted():
    """The ranges are open where the equations need it: eps < 0.5, kappa > 2 eps, dR_in < R*."""
    f = make(epsilon=0.4999, kappa=1.0)
    assert f.alpha_in > 0
    g = make(kappa=0.0020001)
    assert g.alpha_avoid > 0
    h = make(dR_in=23.999)
    assert h.R_in == pytest.approx(0.001)


def test_formation_is_frozen():
    """A Formation is immutable: assignment fails and leaves the value unchanged."""
    f = make()
    with pytest.raises((TypeError, ValueError)):
        f.R_star = 30.0
    assert f.R_star == 24.0


def test_replace_revalidates():
    """replace() gives a validated copy: a bad change raises; a good one leaves the original."""
    f = make()
    with pytest.raises(ValueError, match=r"dR_in = 30\.0"):
        f.replace(dR_in=30.0)
    with pytest.raises(ValueError, match=r"epsilon = 0\.6"):
        f.replace(epsilon=0.6)
    with pytest.raises(ValueError, match=r"gamma = 0\.5"):
        f.replace(shape="circle")
    with pytest.raises(ValueError, match="R_Star"):
        f.replace(R_Star=1.0)
    g = f.replace(R_star=30.0, center=(1.0, 2.0))
    assert (g.R_star, g.center, g.gamma) == (30.0, (1.0, 2.0), 0.5)
    assert (f.R_star, f.center) == (24.0, (0.0, 0.0))


def test_derived_parameters_of_table2_ellipse():
    """(6), (7), (18)-(22), (27), (29) for Table II's ellipse."""
    f = make()
    assert (f.R_in, f.R_out) == (22.0, 26.0)
    assert f.semi_axes == (24.0, 12.0)
    assert f.alpha_in == pytest.approx(math.log(999.0) / 2.0, rel=1e-13)
    assert f.alpha_perp_out == pytest.approx(-math.log(0.001) / 4.0, rel=1e-13)
    assert f.alpha_avoid == pytest.approx(math.log(999.0) / 4.4, rel=1e-13)
    assert f.perimeter == pytest.approx(math.pi * math.sqrt(1368.0), rel=1e-14)
    assert f.dR_avoid_max(10) == pytest.approx(11.62, abs=0.005)
    d = f.derived(10)
    for key in ("R_in", "R_out", "alpha_in", "alpha_out", "alpha_perp", "alpha_avoid",
                "perimeter", "dR_avoid_max"):
        assert key in d
    assert d["dR_avoid_max"] == f.dR_avoid_max(10)
    with pytest.raises(ValueError, match="n_robots = 0"):
        f.dR_avoid_max(0)


# --- the ends of every range ------------------------------------------------------------------

LENGTH_ENDS = (1e-9, 1e9)
EPS_ENDS = (1e-15, 0.49999999999999994)  # the largest float below 0.5


def extreme_formations():
    """Every combination of the smallest and largest value of each parameter (2^8)."""
    for R, din, dout, dav, gamma, big_kappa, eps, c in itertools.product(
        (2e-9, 1e9), LENGTH_ENDS, LENGTH_ENDS, LENGTH_ENDS, (1e-6, 1e6), (False, True),
        EPS_ENDS, (-1e9, 1e9),
    ):
        kappa = 1e6 if big_kappa else math.nextafter(2.0 * eps, 1.0)  # just above 2 epsilon
        yield Formation(R_star=R, dR_in=min(din, R / 2), dR_out=dout, dR_avoid=dav, gamma=gamma,
                        kappa=kappa, epsilon=eps, center=(c, -c), heading=1e3)


def test_the_ends_of_every_range_give_finite_derived_parameters():
    """(6), (7), (18)-(22), (27), (29) at the ends of Table I's ranges: all finite, without
    an OverflowError (the perimeter once overflowed for R* = 1e300)."""
    n = 0
    for f in extreme_formations():
        values = [*f.field_params(), *f.derived(1).values(), f.perimeter,
                  f.dR_avoid_max(1), f.dR_avoid_max(1_000_000)]
        assert all(math.isfinite(v) for v in values), f
        assert f.alpha_avoid > 0 and f.R_in > 0, f
        n += 1
    assert n == 2**8


TOO_LARGE = [
    (dict(R_star=1e300), "R_star = 1e+300", "<= 1e9"),
    (dict(R_star=1.0000001e9), "R_star = 1000000100.0", "<= 1e9"),
    (dict(dR_in=1e300, R_star=1e301), "R_star = 1e+301", "<= 1e9"),
    (dict(dR_out=1e300), "dR_out = 1e+300", "<= 1e9"),
    (dict(dR_avoid=1e300), "dR_avoid = 1e+300", "<= 1e9"),
    (dict(kappa=1e300), "kappa = 1e+300", "<= 1e6"),
    (dict(gamma=1e300), "gamma = 1e+300", "1e6"),
    (dict(center=(1e300, 0.0)), "center = [1e+300, 0.0]", "1e9"),
    (dict(center=(0.0, -1.5e9)), "center = [0.0, -1500000000.0]", "1e9"),
]


@pytest.mark.parametrize(("changes", "shown", "allowed"), TOO_LARGE,
                         ids=[f"{c}" for c, *_ in TOO_LARGE])
def test_values_past_the_largest_are_refused(changes, shown, allowed):
    """Upper bounds that keep (22) and (29) finite, in the message of Table I's ranges."""
    with pytest.raises(ValueError) as excinfo:
        make(**changes)
    msg = str(excinfo.value)
    assert f"{shown} is not allowed: must be" in msg and allowed in msg


def test_the_largest_values_are_accepted():
    f = make(R_star=1e9, dR_in=1e9 / 2, dR_out=1e9, dR_avoid=1e9, kappa=1e6, gamma=1e6,
             center=(1e9, -1e9))
    assert math.isfinite(f.perimeter) and math.isfinite(f.dR_avoid_max(1))


@pytest.mark.parametrize("changes", [dict(R_star=True), dict(gamma="0.5"), dict(kappa=b"1"),
                                     dict(heading=True), dict(center=(0.0, False)),
                                     dict(center="0 0")])
def test_booleans_and_strings_are_not_numbers(changes):
    """pydantic would read True as 1.0 and "0.5" as 0.5; a formation parameter is a number."""
    with pytest.raises(ValueError, match=r"is not allowed: must be .*numbers?"):
        make(**changes)


def test_integers_and_numpy_numbers_are_numbers():
    f = make(R_star=24, center=(np.float32(1.5), np.int64(2)), heading=np.float64(0.25))
    assert (f.R_star, f.center, f.heading) == (24.0, (1.5, 2.0), 0.25)
    assert isinstance(f.R_star, float)


# --- presets (Tables II, III, IV) -------------------------------------------------------------

TABLES = {
    # name: (shape, R*, kappa, gamma, dR_in, dR_out, dR_avoid, eps, N)
    "paper-ellipse": ("ellipse", 24, 1, 0.5, 2, 2, 4.4, 0.001, 10),
    "paper-circle": ("circle", 12, 1, 1.0, 2, 2, 3, 0.001, 10),
    "paper-arc": ("arc", 100, 1, 1.0, 2, 2, 6, 0.001, 10),
    "paper-influx": ("ellipse", 12, 1, 0.5, 2, 2, 4.4, 0.001, 5),
    "field-ellipse": ("ellipse", 7, 1, 1.0, 4, 4, 5, 0.001, 4),
    "field-line": ("leader_follower_line", 3, 1, 1.0, 1, 1, 5, 0.001, 3),
}


def table_row(f: Formation) -> tuple:
    return (f.R_star, f.kappa, f.gamma, f.dR_in, f.dR_out, f.dR_avoid, f.epsilon)


@pytest.mark.parametrize("name", sorted(TABLES))
def test_preset_has_table_values(name):
    """Tables II, III, IV: each preset has the paper's R*, kappa, gamma, dR_*, eps and N."""
    shape, *row, n = TABLES[name]
    p = get_preset(name)
    assert p.name == name and PRESETS[name] is p
    assert p.formation.shape == shape
    assert table_row(p.formation) == tuple(float(x) for x in row)
    assert p.n_robots == n
    assert p.formation.center == (0.0, 0.0) and p.formation.heading == 0.0


def test_influx_preset_before_and_after():
    """Table III: 5 robots at R* = 12 before the influx, 10 at R* = 24 after it."""
    p = get_preset("paper-influx")
    assert (p.formation.R_star, p.n_robots) == (12.0, 5)
    assert p.after is not None
    assert (p.after.R_star, p.n_robots_after) == (24.0, 10)
    assert table_row(p.after) == (24.0, 1.0, 0.5, 2.0, 2.0, 4.4, 0.001)


def test_get_preset_unknown_lists_known_names():
    """An unknown preset name raises KeyError listing every known name."""
    with pytest.raises(KeyError) as excinfo:
        get_preset("paper-elipse")
    msg = str(excinfo.value)
    assert "paper-elipse" in msg
    for name in TABLES:
        assert name in msg


# --- the dispersion bound (29) ---------------------------------------------------------------


def test_check_dispersion_quiet_below_bound():
    """(29): Table II's dR_avoid = 4.4 is below the bound 11.62 m for 10 robots: no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_dispersion(get_preset("paper-ellipse").formation, 10) is True
        assert check_dispersion(get_preset("paper-circle").formation, 10) is True


def test_check_dispersion_warns_above_bound():
    """(29): 30 robots on Table II's ellipse give a bound of 3.87 m < 4.4 m: DispersionWarning."""
    f = get_preset("paper-ellipse").formation
    bound = f.perimeter / 30
    assert bound == pytest.approx(3.873, abs=1e-3)
    with pytest.warns(DispersionWarning) as record:
        assert check_dispersion(f, 30) is False
    assert len(record) == 1
    assert f"{bound:.3g}" in str(record[0].message)
    assert "4.4" in str(record[0].message)


def test_check_dispersion_at_exactly_the_bound_is_quiet():
    """(29) is an upper bound with <=: dR_avoid equal to perimeter / N does not warn."""
    f = make()
    g = f.replace(dR_avoid=f.dR_avoid_max(7))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_dispersion(g, 7) is True
    with pytest.warns(DispersionWarning):
        check_dispersion(g.replace(dR_avoid=g.dR_avoid * (1 + 1e-9)), 7)


def test_check_dispersion_ignores_lines():
    """(29) governs ellipses and circles, not the line field (30)."""
    f = line(length=20.0, width=2.0, dR_avoid=50.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_dispersion(f, 10) is True


# --- shape constructors ----------------------------------------------------------------------


def test_shape_constructors():
    """Section IV: ellipse/circle/arc keep R*; a line is a skinny ellipse of length 2A, width 2B."""
    assert ellipse(24.0, 0.5, 2.0, 2.0, 4.4).shape == "ellipse"
    c = circle(12.0, 2.0, 2.0, 3.0)
    assert (c.shape, c.gamma) == ("circle", 1.0)
    assert arc(100.0, 6.0).shape == "arc"
    ln = line(length=30.0, width=3.0, dR_avoid=5.0)
    assert (ln.shape, ln.R_star, ln.is_line) == ("line", 15.0, True)
    assert ln.semi_axes == pytest.approx((15.0, 1.5))
    assert ln.dR_out == pytest.approx(1.5)


# --- propose (Section IV) --------------------------------------------------------------------


def min_R_star(n: int, shape: str, vehicle_radius: float, gamma: float = 0.5) -> float:
    """The smallest R* that holds N robots 8 vehicle radii apart at 90 % of (29)."""
    g = 1.0 if shape == "circle" else gamma
    share = 2.0 if shape == "arc" else 1.0
    return share * n * 8.0 * vehicle_radius / (0.9 * ellipse_perimeter(1.0, g))


def check_proposal(f: Formation, n: int, shape: str, vr: float) -> None:
    assert f.shape == shape
    assert 0 < f.dR_in < f.R_star and f.dR_out > 0
    assert f.dR_avoid >= 8.0 * vr * (1 - 1e-12)  # far enough apart for the bodies
    if shape in ("ellipse", "circle"):
        assert f.dR_avoid <= f.dR_avoid_max(n)  # (29)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert check_dispersion(f, n)
    if shape == "circle":
        assert f.gamma == 1.0
    if shape == "arc":  # Section IV-B: about half of the perimeter stays empty
        assert 0.35 <= n * f.dR_avoid / f.perimeter <= 0.6
    if shape == "line":  # Section IV-C: long enough for N members dR_avoid apart, wide enough
        assert 2 * f.R_star >= (n - 1) * f.dR_avoid
        assert 2 * f.gamma * f.R_star >= 2 * vr


@pytest.mark.parametrize("shape", ["ellipse", "circle", "arc", "line"])
@pytest.mark.parametrize("vr", [0.1, 0.3, 1.0])
def test_propose_with_given_R_star_is_valid(shape, vr):
    """Section IV: proposals for N = 1..40 and a roomy R* meet (29) and the shape's rules."""
    for n in range(1, 41):
        for k in (1.5, 4.0):
            R = k * (min_R_star(n, shape, vr) if shape != "line" else 1.25 * n * 8 * vr / 2)
            check_proposal(propose(n, shape, vehicle_radius=vr, R_star=R), n, shape, vr)


@pytest.mark.parametrize("shape", ["ellipse", "circle", "arc", "line"])
def test_propose_chooses_R_star_for_any_n(shape):
    """Section IV: propose(N, shape) with R* left to it gives a valid formation for N = 1..60."""
    for n in range(1, 61):
        check_proposal(propose(n, shape), n, shape, 0.3)


def test_propose_default_ellipse_ten_robots():
    """Section IV: the default proposal for 10 robots of 0.3 m is an ellipse within (29)."""
    f = propose(10)
    check_proposal(f, 10, "ellipse", 0.3)
    assert f.dR_avoid == pytest.approx(0.9 * f.dR_avoid_max(10), rel=1e-12)


@pytest.mark.parametrize("shape", ["ellipse", "circle", "arc"])
def test_propose_rejects_too_small_R_star(shape):
    """Section IV-A: an R* whose perimeter cannot hold N robots raises a ValueError saying so."""
    need = min_R_star(10, shape, 0.3)
    with pytest.raises(ValueError, match="too small"):
        propose(10, shape, R_star=0.5 * need)


def test_propose_rejects_too_short_line():
    """Section IV-C: a line too short to hold N robots must raise, as the docstring says."""
    with pytest.raises(ValueError, match="too small"):
        propose(10, "line", R_star=0.1)


def test_propose_rejects_bad_sizes():
    """propose(): N < 1 and a non-positive or non-finite vehicle radius raise ValueError."""
    with pytest.raises(ValueError, match="n_robots = 0"):
        propose(0)
    for vr in (0.0, -0.3, NAN, INF):
        with pytest.raises(ValueError, match="vehicle_radius"):
            propose(5, vehicle_radius=vr)


def test_propose_rejects_unknown_shape():
    """propose() takes ellipse, circle, arc or line; anything else is an error."""
    with pytest.raises(ValueError):
        propose(5, shape="hexagon")  # type: ignore[arg-type]


# --- geometry: r and in_band -----------------------------------------------------------------


def test_r_and_in_band_of_table2_ellipse():
    """(11) corrected (E10), (16): the band is R_in <= r <= R_out, edges included."""
    f = make()
    p = np.array([[24.0, 0.0], [0.0, 12.0], [22.0, 0.0], [0.0, 13.0], [26.0, 0.0],
                  [21.99, 0.0], [26.01, 0.0], [0.0, 0.0], [0.0, 24.0], [12.0, 0.0]])
    np.testing.assert_allclose(f.r(p), [24, 24, 22, 26, 26, 21.99, 26.01, 0, 48, 12], rtol=1e-14)
    assert f.in_band(p).tolist() == [True, True, True, True, True, False, False, False, False,
                                     False]


def test_r_and_in_band_follow_centre_and_heading():
    """(3) corrected (E2): r is measured in the formation frame R(-phi)(p - c)."""
    f = make(center=(100.0, 200.0), heading=math.pi / 2)
    # the formation's x-axis points along world +y: A = 24 along y, B = 12 along x
    p = np.array([[100.0, 224.0], [112.0, 200.0], [124.0, 200.0], [100.0, 212.0]])
    np.testing.assert_allclose(f.r(p), [24.0, 24.0, 48.0, 12.0], rtol=1e-12)
    assert f.in_band(p).tolist() == [True, True, False, False]
    np.testing.assert_allclose(f.to_frame(p[:1]), [[24.0, 0.0]], atol=1e-12)
