"""SIFLC surface (Table III) and CFLC evaluator (eq. (49), Table I) of auvmslib.fuzzy.

The CFLC is compared with a reference built independently of the evaluator:
- memberships from scikit-fuzzy (trimf for the inner sets, trapmf shoulders for NL and PL,
  interp_membership to evaluate them), instead of the evaluator's floor arithmetic and
  clipping;
- the rule base written out literally as Table I (49 labelled rules), instead of the
  evaluator's saturated index sum, and all 49 rules evaluated, not only the 2 x 2 that fire;
- max aggregation per output label and the centre of gravity of the singletons written
  out as sum(mu c) / sum(mu).
scikit-fuzzy's own defuzz('centroid') integrates a piecewise-linear output set and cannot
represent singletons, and skfuzzy.control needs networkx (not a project dependency); hence
the explicit aggregation and defuzzification above.
"""
import math

import numpy as np
import pytest
import skfuzzy

from auvmslib.fuzzy import (SIFLC_TABLE_DS, SIFLC_TABLE_MINUS_U, cflc_output, siflc_minus_u,
                            siflc_u, signed_distance)

# -- SIFLC ---------------------------------------------------------------------------------

PAPER_TABLE_III = [(-0.7, -0.99), (-0.466, -0.66), (-0.233, -0.33), (0.0, 0.0),
                   (0.233, 0.33), (0.466, 0.66), (0.7, 0.99)]


def test_signed_distance_formula():
    assert signed_distance(0.3, 0.5, chi=2.0) == pytest.approx((0.5 + 2.0 * 0.3) / np.sqrt(5.0))
    assert signed_distance(1.0, -1.0) == 0.0  # on the switching line edot + e = 0
    np.testing.assert_allclose(signed_distance(np.array([1.0, -1.0]), np.array([1.0, 0.0])),
                               [2 / np.sqrt(2), -1 / np.sqrt(2)])


def test_table_iii_reproduced_exactly():
    assert list(zip(SIFLC_TABLE_DS, SIFLC_TABLE_MINUS_U)) == PAPER_TABLE_III
    for ds, minus_u in PAPER_TABLE_III:
        assert siflc_minus_u(ds) == minus_u
        assert siflc_u(ds) == -minus_u


def test_siflc_positive_error_gives_positive_minus_u():
    # e = mu_d - mu > 0 (behind the target), not moving: -U > 0, so tau = ... - Kc U pushes
    # towards the target; the same for a positive error rate alone.
    assert siflc_minus_u(signed_distance(0.2, 0.0)) > 0
    assert siflc_minus_u(signed_distance(0.0, 0.2)) > 0
    assert siflc_u(signed_distance(0.2, 0.0)) < 0
    assert siflc_minus_u(signed_distance(-0.2, 0.0)) < 0
    assert siflc_minus_u(signed_distance(0.2, -0.2)) == 0.0  # on the switching line


def test_siflc_saturates_outside_the_table():
    assert siflc_minus_u(0.7001) == 0.99
    assert siflc_minus_u(5.0) == 0.99
    assert siflc_minus_u(-1e6) == -0.99


def test_siflc_linear_between_breakpoints_scalar_and_array():
    for (d0, u0), (d1, u1) in zip(PAPER_TABLE_III, PAPER_TABLE_III[1:]):
        for w in (0.25, 0.5, 0.9):
            ds = d0 + w * (d1 - d0)
            assert siflc_minus_u(ds) == pytest.approx(u0 + w * (u1 - u0), abs=1e-15)
    ds = np.array([[-0.35, 0.1], [0.6, 2.0]])
    values = siflc_minus_u(ds)
    assert values.shape == ds.shape
    np.testing.assert_allclose(values, [[-0.33 - 0.33 * (0.35 - 0.233) / 0.233,
                                         0.33 * 0.1 / 0.233],
                                        [0.66 + 0.33 * (0.6 - 0.466) / 0.234, 0.99]])


def test_siflc_scalar_path_is_np_interp_bit_for_bit():
    """Scalars take a plain-Python path (speed); it must be np.interp's arithmetic exactly,
    at the breakpoints, next to them, in between and outside."""
    rng = np.random.default_rng(3)
    ds = np.concatenate([rng.uniform(-1.0, 1.0, 20000), SIFLC_TABLE_DS,
                         np.nextafter(SIFLC_TABLE_DS, 1.0), np.nextafter(SIFLC_TABLE_DS, -1.0),
                         [-5.0, 5.0, 0.0, -0.0, 1e-300]])
    expected = np.interp(ds, SIFLC_TABLE_DS, SIFLC_TABLE_MINUS_U)
    scalar = np.array([siflc_minus_u(float(value)) for value in ds])
    assert np.array_equal(scalar, expected)
    assert math.isnan(siflc_minus_u(math.nan))


# -- CFLC ----------------------------------------------------------------------------------

SET_NAMES = ("NL", "NM", "NS", "Z", "PS", "PM", "PL")
SINGLETONS = {name: (k - 3) / 3 for k, name in enumerate(SET_NAMES)}
# Table I: rows e = NL..PL, columns edot = NL..PL.
TABLE_I = """
NL NL NL NL NM NS Z
NL NL NL NM NS Z  PS
NL NL NM NS Z  PS PM
NL NM NS Z  PS PM PL
NM NS Z  PS PM PL PL
NS Z  PS PM PL PL PL
Z  PS PM PL PL PL PL
"""
RULES = [(e_set, edot_set, out_set)
         for e_set, row in zip(SET_NAMES, TABLE_I.split("\n")[1:-1])
         for edot_set, out_set in zip(SET_NAMES, row.split())]

# Universe wide enough for the test grid; every vertex of every set is one of its points,
# so linear interpolation of the sampled sets is exact.
UNIVERSE = np.array([-2.0, -1.0, -2 / 3, -1 / 3, 0.0, 1 / 3, 2 / 3, 1.0, 2.0])


def skfuzzy_memberships(values: np.ndarray) -> dict[str, np.ndarray]:
    sets = {"NL": skfuzzy.trapmf(UNIVERSE, [-2.0, -2.0, -1.0, -2 / 3]),
            "PL": skfuzzy.trapmf(UNIVERSE, [2 / 3, 1.0, 2.0, 2.0])}
    for k, name in zip(range(-2, 3), SET_NAMES[1:-1]):
        sets[name] = skfuzzy.trimf(UNIVERSE, [(k - 1) / 3, k / 3, (k + 1) / 3])
    return {name: skfuzzy.interp_membership(UNIVERSE, mf, values) for name, mf in sets.items()}


def reference_cflc(e: np.ndarray, edot: np.ndarray) -> np.ndarray:
    mu_e, mu_edot = skfuzzy_memberships(e), skfuzzy_memberships(edot)
    strength = {name: np.zeros_like(e) for name in SET_NAMES}
    for e_set, edot_set, out_set in RULES:
        strength[out_set] = np.fmax(strength[out_set], np.fmin(mu_e[e_set], mu_edot[edot_set]))
    return (sum(strength[n] * SINGLETONS[n] for n in SET_NAMES)
            / sum(strength[n] for n in SET_NAMES))


def test_table_i_is_toeplitz_with_49_rules():
    assert len(RULES) == 49
    assert {(e_set, edot_set) for e_set, edot_set, _ in RULES} == {
        (a, b) for a in SET_NAMES for b in SET_NAMES}


def test_cflc_agrees_with_skfuzzy_reference_on_grid():
    axis = np.linspace(-1.5, 1.5, 41)  # spacing 0.075: inside and outside [-1, 1]
    axis = np.union1d(axis, [-1.0, -2 / 3, -0.5, -1 / 3, 0.1, 1 / 3, 2 / 3, 1.0])
    e, edot = np.meshgrid(axis, axis, indexing="ij")
    reference = reference_cflc(e, edot)
    evaluated = np.vectorize(cflc_output)(e, edot)
    np.testing.assert_allclose(evaluated, reference, rtol=0, atol=1e-6)
    assert np.abs(evaluated).max() == pytest.approx(1.0)


def test_cflc_agrees_with_reference_at_random_points():
    rng = np.random.default_rng(49)
    e, edot = rng.uniform(-1.2, 1.2, (2, 2000))
    np.testing.assert_allclose(np.vectorize(cflc_output)(e, edot), reference_cflc(e, edot),
                               rtol=0, atol=1e-6)


def test_cflc_signs_and_symmetry():
    assert cflc_output(0.0, 0.0) == 0.0
    assert cflc_output(0.2, 0.0) > 0 and cflc_output(0.0, 0.2) > 0 and cflc_output(0.2, 0.3) > 0
    assert cflc_output(-0.2, -0.3) < 0
    assert cflc_output(0.4, -0.4) == pytest.approx(0.0, abs=1e-15)  # main diagonal: Z
    for e, edot in ((0.3, 0.1), (0.9, -0.2), (0.05, 0.7)):
        assert cflc_output(-e, -edot) == pytest.approx(-cflc_output(e, edot), abs=1e-15)
        assert cflc_output(edot, e) == pytest.approx(cflc_output(e, edot), abs=1e-15)


def test_cflc_on_axis_is_the_input_and_saturates():
    # edot = 0 is fully Z, so rule (e-set i, Z) fires with mu_i(e) and outputs set i: the
    # triangles sum to one and interpolate linearly, so U = e exactly.
    for e in (0.1, 0.25, 0.5, 0.8, -0.6):
        assert cflc_output(e, 0.0) == pytest.approx(e, abs=1e-12)
    assert cflc_output(1.0, 1.0) == 1.0
    assert cflc_output(7.0, 3.0) == 1.0
    assert cflc_output(-7.0, -0.0) == -1.0
    assert cflc_output(5.0, -5.0) == 0.0


def test_cflc_refuses_nan():
    with pytest.raises(ValueError, match="NaN"):
        cflc_output(float("nan"), 0.0)

