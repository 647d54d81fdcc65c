"""Causal suit commands: while G is below the valve's opening G, the command stays at or
below a ready pressure (docs/optimisation.md, "Causal schedules").

A G-valve only knows the G it measures: an optimum that inflates ahead of the onset, because
the NLP knows the profile in advance, is no schedule a suit can fly. With G known (the
protection problems) the condition is a set of bounds on the piecewise-linear commands:
every command knot of an interval in which G is below the opening G at some time is held
at or below the ready pressure. The mesh puts a knot at every crossing of the opening G,
so the bounds are exact there; for another profile on the same grid (``solve(profile=)``)
they are conservative by at most one interval.
"""

from __future__ import annotations

import numpy as np

__all__ = ["READY_MAX_KPA", "crossing_times", "held_knots", "causal_upper_bounds"]

#: the highest ready pressure a problem may ask (a G-valve's pre-pressurisation), kPa
READY_MAX_KPA = 1.5
#: G samples per interval when looking for G below the opening G inside it
SAMPLES_PER_INTERVAL = 32
#: margin (G) below the opening G that counts as below: the knot at a crossing itself sees
#: G = opening to rounding
BELOW_TOL_G = 1e-9
#: step of the scan for crossings, s (the smoothed profiles' corners are ~0.05 s wide)
SCAN_DT_S = 1e-3


def crossing_times(profile, opening_g: float, t0: float, t_end: float) -> list[float]:
    """The times in (t0, t_end) at which G(t) crosses ``opening_g``, either way.

    Parameters
    ----------
    profile : GProfile
        G(t).
    opening_g : float
        The valve's opening G.
    t0, t_end : float
        Horizon, s.

    Returns
    -------
    list of float
        Increasing times, s (:meth:`antig.profiles.GProfile.crossings`, scanned at
        :data:`SCAN_DT_S`).
    """
    return profile.crossings(opening_g, t0, t_end, SCAN_DT_S)


def held_knots(profile, t_knots, opening_g: float) -> np.ndarray:
    """Which command knots must stay at or below the ready pressure.

    Knot k is held when G is below ``opening_g`` at the knot, or somewhere inside an
    interval next to it (:data:`SAMPLES_PER_INTERVAL` samples): with piecewise-linear
    commands the command then stays at or below the ready pressure wherever G is below
    the opening G.

    Parameters
    ----------
    profile : GProfile
        G(t).
    t_knots : array_like (N+1,)
        Knot times, s, increasing.
    opening_g : float
        The valve's opening G.

    Returns
    -------
    numpy.ndarray (N+1,) of bool
    """
    t_knots = np.asarray(t_knots, dtype=float)
    held = np.asarray(profile(t_knots), dtype=float) < opening_g - BELOW_TOL_G
    s = np.arange(1, SAMPLES_PER_INTERVAL) / SAMPLES_PER_INTERVAL
    inner = t_knots[:-1, None] + s[None, :] * np.diff(t_knots)[:, None]
    below = (np.asarray(profile(inner.ravel()), dtype=float).reshape(inner.shape) < opening_g - BELOW_TOL_G).any(axis=1)
    held[:-1] |= below
    held[1:] |= below
    return held


def causal_upper_bounds(tr, profile, opening_g: float, ready_kPa: float) -> np.ndarray:
    """``tr.ubx`` with the commands' causal bounds for ``profile``.

    Parameters
    ----------
    tr : Transcription
        A circulation transcription (commands ``ix_u`` at its knots; the phase clock's
        knots are at the times of its standard-valve run, ``info["t_grid_guess_s"]``).
    profile : GProfile
        G(t) of the solve.
    opening_g : float
        The valve's opening G.
    ready_kPa : float
        The ready pressure, kPa.

    Returns
    -------
    numpy.ndarray (n_w,)
        The upper bounds: the built ones (``info["ubx_built"]``, recorded at the first
        call) with held knots' commands at min(built, ready).
    """
    built = tr.info.setdefault("ubx_built", np.array(tr.ubx, dtype=float))
    ubx = built.copy()
    t_knots = np.asarray(tr.info.get("t_grid_guess_s", tr.t_grid), dtype=float)
    held = held_knots(profile, t_knots, opening_g)
    n_cmd = len(tr.groups or [])
    for i in range(n_cmd):
        ix = tr.ix_u[i][held]
        ubx[ix] = np.minimum(built[ix], ready_kPa / float(tr.c_scale[i]))
    return ubx
