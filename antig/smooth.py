"""Smooth replacements of max, clip and the diode, for equations the optimiser differentiates.

Each takes a width ``w`` (in the unit of its argument) over which the corner is rounded;
all are C-infinity, work on floats, numpy arrays and CasADi expressions, and are exact
away from the corner to within ``w * exp(-|x|/w)``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["softplus", "smooth_max0", "smooth_clip", "smooth_step", "smooth_diode"]


def _sym(*a):
    return any(isinstance(v, (ca.SX, ca.MX, ca.DM)) for v in a)


def softplus(x, w):
    """w * log(1 + exp(x / w)): a smooth max(x, 0) that exceeds it by at most w ln 2.

    Written overflow-safe: max(x, 0) + w log(1 + exp(-|x|/w)).

    Parameters
    ----------
    x : float, ndarray or casadi expression
        Argument, in any unit (mmHg, mL/s, ...).
    w : float or casadi expression
        Width of the rounded corner, in the unit of ``x`` (> 0).

    Returns
    -------
    float, ndarray or casadi expression
        The smooth max(x, 0), in the unit of ``x``; a casadi expression if ``x`` or
        ``w`` is one, otherwise numpy (element-wise).
    """
    if _sym(x, w):
        return ca.fmax(x, 0) + w * ca.log1p(ca.exp(-ca.fabs(x) / w))
    return np.maximum(x, 0) + w * np.log1p(np.exp(-np.abs(x) / w))


def smooth_max0(x, w):
    """Alias of :func:`softplus`: a smooth max(x, 0) of width w.

    Parameters
    ----------
    x : float, ndarray or casadi expression
        Argument, in any unit.
    w : float or casadi expression
        Width of the rounded corner, in the unit of ``x`` (> 0).

    Returns
    -------
    float, ndarray or casadi expression
        ``softplus(x, w)``, in the unit of ``x``.
    """
    return softplus(x, w)


def smooth_clip(x, lo, hi, w):
    """Smooth clip of x to [lo, hi] (hi > lo + few w): lo + softplus(x - lo) - softplus(x - hi).

    At x = lo it returns lo + w ln 2 (rather than lo); for x far below lo it tends to lo,
    far above hi to hi.

    Parameters
    ----------
    x : float, ndarray or casadi expression
        Argument, in any unit.
    lo, hi : float or casadi expression
        Lower and upper limits, in the unit of ``x``.
    w : float or casadi expression
        Width of the rounded corners, in the unit of ``x`` (> 0).

    Returns
    -------
    float, ndarray or casadi expression
        The smoothly clipped value, in the unit of ``x``.
    """
    return lo + softplus(x - lo, w) - softplus(x - hi, w)


def smooth_step(x, w):
    """Logistic step 1 / (1 + exp(-x / w)), written overflow-safe.

    Computed as (1 + tanh(x / (2 w))) / 2.

    Parameters
    ----------
    x : float, ndarray or casadi expression
        Argument, in any unit.
    w : float or casadi expression
        Width of the step, in the unit of ``x`` (> 0).

    Returns
    -------
    float, ndarray or casadi expression
        Dimensionless, from 0 (x << -w) through 1/2 (x = 0) to 1 (x >> w).
    """
    if _sym(x, w):
        return 0.5 * (1 + ca.tanh(x / (2 * w)))
    return 0.5 * (1 + np.tanh(x / (2 * w)))


def smooth_diode(dp, resistance, w, leak=1e-3):
    """Flow through a valve: dp / R forward, a leak of ``leak * dp / R`` backward.

    The switch is a logistic in dp of width ``w`` (pressure unit), so a closed valve
    passes ``leak`` times the forward conductance: a smooth stand-in for a closed valve
    that keeps the Jacobian non-singular.

    Parameters
    ----------
    dp : float, ndarray or casadi expression
        Pressure drop across the valve, upstream minus downstream (antig: mmHg).
    resistance : float or casadi expression
        Forward resistance, in pressure per flow (antig: mmHg s/mL).
    w : float or casadi expression
        Width of the opening switch, in the unit of ``dp`` (> 0).
    leak : float, optional
        Backward conductance as a fraction of the forward one (default 1e-3).

    Returns
    -------
    float, ndarray or casadi expression
        Flow, in the unit of ``dp / resistance`` (antig: mL/s); positive forward.
    """
    s = smooth_step(dp, w)
    return dp / resistance * (leak + (1 - leak) * s)
