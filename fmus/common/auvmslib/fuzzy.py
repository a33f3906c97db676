"""Fuzzy-logic evaluators of the paper's controllers: SIFLC (Table III) and CFLC (eq. (49)).

Both work on normalized quantities (inputs scaled into [-1, 1] by the controller) and know
nothing about the task space; the controllers apply the input and output scales.

Sign convention (paper Section III-A, eq. (21): U_SIFLC is proportional to -ds): Table III
gives -U_SIFLC as an increasing function of the signed distance ds, so a positive error
(e = mu_d - mu > 0) gives a positive -U_SIFLC, which is corrective in the control law
tau = ... - Kc U_SIFLC. The CFLC output is used as tau = Kc U_CFLC, so it is itself
increasing: positive e and edot give a positive U_CFLC.
"""
from __future__ import annotations

import bisect
import math

# -- SIFLC: Table III ----------------------------------------------------------------------
# Signed distance ds (breakpoints) and -U_SIFLC at them; linear in between, saturated outside.
SIFLC_TABLE_DS = (-0.7, -0.466, -0.233, 0.0, 0.233, 0.466, 0.7)
SIFLC_TABLE_MINUS_U = (-0.99, -0.66, -0.33, 0.0, 0.33, 0.66, 0.99)


def signed_distance(e, edot, chi: float = 1.0):
    """ds = (edot + chi e) / sqrt(1 + chi^2), eq. (19): the signed distance of the phase-plane
    point (e, edot) from the switching line edot + chi e = 0; scalars or arrays."""
    return (edot + chi * e) / math.sqrt(1.0 + chi * chi)


_TABLE_SLOPES = tuple((u1 - u0) / (d1 - d0) for d0, d1, u0, u1 in zip(
    SIFLC_TABLE_DS, SIFLC_TABLE_DS[1:], SIFLC_TABLE_MINUS_U, SIFLC_TABLE_MINUS_U[1:]))


def siflc_minus_u(ds):
    """-U_SIFLC for a signed distance ds (scalar or array): the Table III piecewise-linear
    surface, increasing in ds, saturating at +-0.99 for |ds| >= 0.7.

    Arrays go to numpy.interp (numpy is imported for them only); a scalar takes the same
    arithmetic in plain Python (bit for bit numpy.interp's: slope (u[j+1] - u[j]) /
    (d[j+1] - d[j]) times (ds - d[j]) plus u[j]), which costs a tenth of a call into numpy."""
    if not isinstance(ds, (float, int)):
        import numpy
        return numpy.interp(ds, SIFLC_TABLE_DS, SIFLC_TABLE_MINUS_U)
    if ds >= SIFLC_TABLE_DS[-1]:
        return SIFLC_TABLE_MINUS_U[-1]
    if ds < SIFLC_TABLE_DS[0]:
        return SIFLC_TABLE_MINUS_U[0]
    if ds != ds:
        return math.nan
    j = bisect.bisect_right(SIFLC_TABLE_DS, ds) - 1
    return _TABLE_SLOPES[j] * (ds - SIFLC_TABLE_DS[j]) + SIFLC_TABLE_MINUS_U[j]


def siflc_u(ds):
    """U_SIFLC = -siflc_minus_u(ds): decreasing in ds (eq. (21), U_SIFLC ~ -ds)."""
    return -siflc_minus_u(ds)


# -- CFLC: eq. (49), Table I ----------------------------------------------------------------
# Seven sets NL NM NS Z PS PM PL, index k = -3..3, triangle peaks and output singletons at k/3.
CFLC_LEVELS = 3  # sets on each side of Z


def _fuzzify(x: float) -> tuple[int, float]:
    """Index i of the lower of the two sets that x (clipped to [-1, 1]) belongs to, and its
    membership in set i + 1 (the membership in set i is one minus that): neighbouring
    triangles cross at 0.5, so exactly these two sets can be non-zero. Clipping makes the
    end sets shoulders (membership 1 beyond +-1)."""
    if x != x:
        raise ValueError("CFLC input is NaN: check the error and its rate fed to the controller")
    scaled = CFLC_LEVELS * min(max(x, -1.0), 1.0)
    lower = min(math.floor(scaled), CFLC_LEVELS - 1)
    return lower, scaled - lower


def _saturated(k: int) -> int:
    return -CFLC_LEVELS if k < -CFLC_LEVELS else CFLC_LEVELS if k > CFLC_LEVELS else k


def cflc_output(e: float, edot: float) -> float:
    """U_CFLC in [-1, 1] for normalized error e and error rate edot (clipped to [-1, 1]).

    Mamdani inference over the 49-rule Toeplitz table (the output set of e-set i and
    edot-set j is the saturated sum i + j), min as AND, rules with the same output set
    combined by max, centre of gravity over the singletons k/3. Only the 2 x 2 rules of the
    two sets each input belongs to fire; they reach output sets k, k+1 (two rules) and k+2,
    k = i + j, some of which merge when saturated."""
    i, e_upper = _fuzzify(e)
    j, edot_upper = _fuzzify(edot)
    e_lower, edot_lower = 1.0 - e_upper, 1.0 - edot_upper
    low = min(e_lower, edot_lower)  # rule (i, j)
    mid = max(min(e_lower, edot_upper), min(e_upper, edot_lower))  # rules (i, j+1), (i+1, j)
    high = min(e_upper, edot_upper)  # rule (i+1, j+1)
    k_low, k_mid, k_high = _saturated(i + j), _saturated(i + j + 1), _saturated(i + j + 2)
    if k_high == k_mid:
        mid, high = max(mid, high), 0.0
    if k_low == k_mid:
        mid, low = max(mid, low), 0.0
    # low + mid + high >= 0.5: each input has a membership >= 0.5 in one of its two sets.
    return (k_low * low + k_mid * mid + k_high * high) / (CFLC_LEVELS * (low + mid + high))
