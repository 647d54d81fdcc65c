"""The G profile G(t) (:class:`GProfile`): a piecewise-linear function of its knots (t in
s, G in multiples of standard gravity) rounded by a logistic kernel of width ``smooth_s``,
the same function on floats, numpy arrays and CasADi expressions (docs/profiles.md)."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np
from scipy.special import expit

from ..backend import is_symbolic

#: Default smoothing width, s (see the module notes for the choice and its effect).
SMOOTH_S = 0.025
#: Default vertical tolerance of the Ramer-Douglas-Peucker thinning of recordings, G: a
#: fifth of the 0.1-G resolution to which G tolerances are reported.
THIN_TOL_G = 0.02
#: Header of antig's G-profile CSV files.
CSV_HEADER = "t_s,gz"
_EXP_CLAMP = 700.0  # exp(700) ~ 1e304 is finite; only applied in unselected branches
_CUTOFF = 50.0  # corner corrections beyond 50 w are below 2e-22 w |ds|


# --------------------------------------------------------------------------- helpers
_is_casadi = is_symbolic


def _ca_softplus(x):
    """Overflow-safe, analytic log(1 + exp(x)) for casadi (exact AD at every x)."""
    return ca.if_else(
        x > 0,
        x + ca.log1p(ca.exp(-ca.fmax(x, -_EXP_CLAMP))),
        ca.log1p(ca.exp(ca.fmin(x, _EXP_CLAMP))),
    )


def _ca_logistic(x):
    """Logistic 1/(1 + exp(-x)) = (1 + tanh(x/2))/2 for casadi (no overflow anywhere)."""
    return 0.5 * (1.0 + ca.tanh(0.5 * x))


def _real(name: str, value: Any) -> float:
    """``value`` as a finite float, or a ValueError naming the parameter."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    try:
        v = float(value)
    except OverflowError:  # an integer beyond any float
        v = math.inf
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return v


def _positive(name: str, value: Any, allow_zero: bool = False) -> float:
    v = _real(name, value)
    if v < 0 or (v == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be {kind}, got {value!r}")
    return v


def _fmt(x: float) -> str:
    return f"{x:.4g}"


# --------------------------------------------------------------------------- the class
class GProfile:
    r"""A smooth +Gz acceleration profile built from piecewise-linear knots.

    ``G(t) = g_0 + sum_k (s_k - s_{k-1}) w softplus((t - t_k)/w)`` (see the module notes):
    the piecewise-linear profile through the knots, constant outside them, convolved with
    a logistic kernel of scale ``w = smooth_s``. Immutable.

    Parameters
    ----------
    t_s : array_like
        Knot times, s, strictly increasing, at least 2.
    gz : array_like
        Knot values, G (multiples of standard gravity, +Gz head-to-foot). No range check
        here; the constructors check :data:`G_RANGE`.
    smooth_s : float, optional
        Smoothing width w, s (> 0); default :data:`SMOOTH_S`.
    label : str, optional
        Short human-readable name, used by :meth:`describe` and ``repr``.

    Notes
    -----
    Calling the profile evaluates G: a float gives a float, an array an array of the same
    shape, a casadi ``SX``/``MX``/``DM`` an expression of the same kind.
    """

    __slots__ = ("_t", "_g", "_w", "_label", "_slopes", "_ds", "_active")

    def __init__(self, t_s, gz, smooth_s: float = SMOOTH_S, label: str | None = None):
        t = np.array(t_s, dtype=float).ravel()
        g = np.array(gz, dtype=float).ravel()
        if t.shape != g.shape:
            raise ValueError(f"t_s and gz must have the same length, got {t.size} and {g.size}")
        if t.size < 2:
            raise ValueError(f"a G profile needs at least 2 knots, got {t.size}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(g))):
            raise ValueError("knot times and values must be finite")
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0)) + 1
            raise ValueError(
                f"knot times must increase strictly: t_s[{i}] = {t[i]:g} s is not greater "
                f"than t_s[{i - 1}] = {t[i - 1]:g} s"
            )
        self._w = _positive("smooth_s", smooth_s)
        t.setflags(write=False)
        g.setflags(write=False)
        self._t, self._g = t, g
        slopes = np.diff(g) / dt
        slopes.setflags(write=False)
        self._slopes = slopes
        ds = np.diff(np.concatenate(([0.0], slopes, [0.0])))
        ds.setflags(write=False)
        self._ds = ds
        self._active = np.flatnonzero(ds != 0.0)
        self._label = "G profile" if label is None else str(label)

    # ----------------------------------------------------------------- properties
    @property
    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """Knot times (s) and values (G) of the piecewise-linear profile, as copies."""
        return self._t.copy(), self._g.copy()

    @property
    def slopes(self) -> np.ndarray:
        """Segment slopes s_k, G/s (``len(knots) - 1`` of them)."""
        return self._slopes.copy()

    @property
    def smooth_s(self) -> float:
        """Smoothing width w, s."""
        return self._w

    @property
    def label(self) -> str:
        """Short name of the profile."""
        return self._label

    @property
    def start(self) -> float:
        """Time of the first knot, s (G is constant, ``knots[1][0]``, before it)."""
        return float(self._t[0])

    @property
    def duration(self) -> float:
        """Time of the last knot, s (G is constant, ``knots[1][-1]``, after it)."""
        return float(self._t[-1])

    @property
    def peak(self) -> float:
        """Largest knot value, G: the nominal peak of the piecewise-linear profile.

        The smooth profile never exceeds it; it reaches it to within ``w ln2 |ds|`` where
        the peak is a single corner, and exactly on a plateau.
        """
        return float(np.max(self._g))

    def crossings(self, level: float, t0: float | None = None, t1: float | None = None,
                  scan_dt: float = 1e-3) -> list[float]:
        """The times in (t0, t1) at which G(t) crosses ``level``, either way.

        Parameters
        ----------
        level : float
            G.
        t0, t1 : float, optional
            The window, s (default the profile's first and last knot).
        scan_dt : float
            Step of the scan for sign changes, s (the smoothed corners are ~0.05 s wide);
            each is refined by Brent's method to 1e-12 s.

        Returns
        -------
        list of float
            Increasing times, s.
        """
        from scipy.optimize import brentq

        t0 = self.start if t0 is None else float(t0)
        t1 = self.duration if t1 is None else float(t1)
        t = np.linspace(t0, t1, max(2, int(np.ceil((t1 - t0) / scan_dt)) + 1))
        d = self._numpy_value(t) - level
        return [float(brentq(lambda s: float(self(s)) - level, t[k], t[k + 1], xtol=1e-12))
                for k in np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)]

    def onset(self, rise_g: float = 0.1) -> float | None:
        """The G onset: the first time G exceeds its initial value by ``rise_g``, s.

        The time base of exported schedules' ``t_from_onset_s`` (docs/outputs.md).

        Parameters
        ----------
        rise_g : float
            The rise that marks the onset, G (default 0.1 G).

        Returns
        -------
        float or None
            The first upward crossing of that level (:meth:`crossings`), or None when G
            never rises that far above its initial value.
        """
        level = float(self(self.start)) + rise_g
        return next((t for t in self.crossings(level) if self.rate(t) > 0), None)

    # ----------------------------------------------------------------- evaluation
    def __call__(self, t):
        """G at time(s) ``t`` (s): float -> float, array -> array, casadi -> casadi."""
        if _is_casadi(t):
            return self._casadi_value(t)
        arr = np.asarray(t, dtype=float)
        out = self._numpy_value(arr.ravel()).reshape(arr.shape)
        return float(out) if out.ndim == 0 else out

    def rate(self, t):
        """dG/dt at time(s) ``t``, G/s: ``sum_k ds_k * logistic((t - t_k)/w)`` (analytic).

        Parameters
        ----------
        t : float, array_like or casadi SX/MX/DM
            Time, s.

        Returns
        -------
        Same kind as ``t``: the onset rate in G/s.
        """
        if _is_casadi(t):
            w = self._w
            acc = 0.0 * t
            for k in self._active:
                acc = acc + float(self._ds[k]) * _ca_logistic((t - float(self._t[k])) / w)
            return acc
        arr = np.asarray(t, dtype=float)
        out = self._numpy_rate(arr.ravel()).reshape(arr.shape)
        return float(out) if out.ndim == 0 else out

    def _near(self, ts: np.ndarray):
        """(k, lo, hi) for each corner: the sorted samples ts[lo:hi] within 50 w of t_k."""
        c = _CUTOFF * self._w
        tk = self._t[self._active]
        lo = np.searchsorted(ts, tk - c, side="left")
        hi = np.searchsorted(ts, tk + c, side="right")
        return zip(self._active, lo, hi)

    def _numpy_value(self, tf: np.ndarray) -> np.ndarray:
        lin = np.interp(tf, self._t, self._g)
        if self._active.size == 0 or tf.size == 0:
            return lin
        order = np.argsort(tf, kind="stable")
        ts = tf[order]
        corr = np.zeros_like(ts)
        w = self._w
        for k, lo, hi in self._near(ts):
            if hi > lo:
                u = np.abs(ts[lo:hi] - self._t[k]) / w
                corr[lo:hi] += self._ds[k] * w * np.log1p(np.exp(-u))
        out = lin.copy()
        out[order] += corr
        return out

    def _numpy_rate(self, tf: np.ndarray) -> np.ndarray:
        # slope of the segment containing t (a knot belongs to the segment on its right),
        # plus the corrections logistic(x) - step(x) of the nearby corners
        s_ext = np.concatenate(([0.0], self._slopes, [0.0]))
        base = s_ext[np.searchsorted(self._t, tf, side="right")]
        if self._active.size == 0 or tf.size == 0:
            return base
        order = np.argsort(tf, kind="stable")
        ts = tf[order]
        corr = np.zeros_like(ts)
        for k, lo, hi in self._near(ts):
            if hi > lo:
                x = (ts[lo:hi] - self._t[k]) / self._w
                corr[lo:hi] += self._ds[k] * np.where(x < 0, expit(x), -expit(-x))
        out = base.astype(float)
        out[order] += corr
        return out

    def _casadi_value(self, t):
        w = self._w
        acc = 0.0 * t + float(self._g[0])
        for k in self._active:
            acc = acc + float(self._ds[k]) * w * _ca_softplus((t - float(self._t[k])) / w)
        return acc

    def second_derivative(self, t):
        """d2G/dt2 at time(s) ``t``, G/s^2: ``sum_k ds_k sigma(x)(1 - sigma(x))/w`` (numpy).

        Parameters
        ----------
        t : float or array_like
            Time, s.

        Returns
        -------
        float or ndarray
            The jerk of the profile, G/s^2; at most ``|ds|/(4 w)`` at an isolated corner.
        """
        arr = np.asarray(t, dtype=float)
        tf = arr.ravel()
        out = np.zeros_like(tf)
        for k in self._active:
            x = (tf - self._t[k]) / self._w
            out += self._ds[k] * expit(x) * expit(-x) / self._w
        out = out.reshape(arr.shape)
        return float(out) if out.ndim == 0 else out

    def linear(self, t):
        """The unsmoothed piecewise-linear profile at ``t`` (numpy), G.

        Constant (the first or last knot value) outside the knots.

        Parameters
        ----------
        t : float or array_like
            Time, s.

        Returns
        -------
        float or ndarray
            G, a float for a scalar ``t``, else an array of the shape of ``t``.
        """
        out = np.interp(np.asarray(t, dtype=float), self._t, self._g)
        return float(out) if np.ndim(out) == 0 else out

    def casadi_function(self, name: str = "G") -> ca.Function:
        """A casadi Function ``t (s) -> [G, dG/dt]`` built on an SX symbol.

        Parameters
        ----------
        name : str, optional
            Function name.

        Returns
        -------
        casadi.Function
            One scalar input ``t`` and outputs ``G`` (G) and ``rate`` (G/s).
        """
        t = ca.SX.sym("t")
        return ca.Function(name, [t], [self(t), self.rate(t)], ["t"], ["G", "rate"])

    # ----------------------------------------------------------------- accuracy
    def smoothing_error_bound(self) -> float:
        """Rigorous bound of max over t of |G(t) - G_lin(t)|, G.

        ``max_j w sum_k |ds_k| log(1 + exp(-|t_j - t_k|/w))``: the envelope of the corner
        corrections is convex between knots, so its maximum over all t is at a knot. It
        is attained at an isolated corner (``w ln 2 |ds|``); neighbouring corners of
        opposite sign make the true deviation smaller.

        Returns
        -------
        float
            The bound, G.
        """
        if self._active.size == 0:
            return 0.0
        tk = self._t[self._active]
        ads = np.abs(self._ds[self._active])
        best = 0.0
        for tj in tk:
            u = np.abs(tj - tk) / self._w
            best = max(best, float(np.sum(ads * np.log1p(np.exp(-u)))))
        return self._w * best

    # ----------------------------------------------------------------- derived profiles
    def with_smoothing(self, smooth_s: float) -> "GProfile":
        """The same knots with another smoothing width ``smooth_s`` (s).

        Parameters
        ----------
        smooth_s : float
            Smoothing width, s (> 0).

        Returns
        -------
        GProfile
            A new profile with the same knots and label.

        Raises
        ------
        ValueError
            For a non-positive ``smooth_s``.
        """
        return GProfile(self._t, self._g, smooth_s=smooth_s, label=self._label)

    def thinned(self, tol_g: float = THIN_TOL_G) -> "GProfile":
        """The profile with knots removed by Ramer-Douglas-Peucker, tolerance ``tol_g`` (G).

        The thinned piecewise-linear profile stays within ``tol_g`` of this one at every t
        (so does the smoothed one: the smoothing is an averaging kernel).

        Parameters
        ----------
        tol_g : float, optional
            Vertical tolerance, G (>= 0; default :data:`THIN_TOL_G`).

        Returns
        -------
        GProfile
            A new profile with a subset of the knots, the same smoothing width and label.

        Raises
        ------
        ValueError
            For a negative ``tol_g``.
        """
        t, g = thin_points(self._t, self._g, tol_g)
        return GProfile(t, g, smooth_s=self._w, label=self._label)

    # ----------------------------------------------------------------- output
    def samples(self, dt: float, t_end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The smooth profile on a uniform grid from the first knot to ``t_end``.

        Parameters
        ----------
        dt : float
            Largest grid spacing, s (> 0); the grid is ``linspace(start, t_end, n)`` with
            the fewest points whose spacing is at most ``dt``, both ends included.
        t_end : float, optional
            Last sample time, s; default :attr:`duration`.

        Returns
        -------
        t, g : ndarray
            Sample times (s) and G values.

        Raises
        ------
        ValueError
            For a non-positive ``dt`` or a ``t_end`` not after the first knot.
        """
        dt = _positive("dt", dt)
        t_end = self.duration if t_end is None else _real("t_end", t_end)
        if t_end <= self.start:
            raise ValueError(f"t_end = {t_end:g} s must be after the first knot ({self.start:g} s)")
        n = int(math.ceil((t_end - self.start) / dt - 1e-9)) + 1
        t = np.linspace(self.start, t_end, n)
        return t, self(t)

    def to_csv(self, path, dt: float | None = None, t=None) -> None:
        """Write ``t_s,gz`` CSV: the knots, or the smooth profile sampled on a grid.

        Parameters
        ----------
        path : str or os.PathLike
            Output file.
        dt : float, optional
            Write the smooth profile on :meth:`samples` (``dt``) instead of the knots.
        t : array_like, optional
            Write the smooth profile at these times (s) instead of the knots.

        Raises
        ------
        ValueError
            If both ``dt`` and ``t`` are given.
        OSError
            If the file cannot be written.

        Notes
        -----
        Without ``dt`` or ``t`` the knots are written, so that ``from_csv(path,
        smooth_s=p.smooth_s, thin_tol_g=0)`` rebuilds exactly this profile. Values are
        written with ``repr`` (shortest exact round trip). Sampled rows are smoothed again
        when read back: ROR sampled at 0.01 s and read with the same ``smooth_s`` differs
        from the original by up to 0.046 G at the corners (measured); read with a fifth of
        it, by 0.003 G.
        """
        if dt is not None and t is not None:
            raise ValueError("give dt or t, not both")
        if dt is not None:
            ts, gs = self.samples(dt)
        elif t is not None:
            ts = np.asarray(t, dtype=float).ravel()
            gs = self(ts)
        else:
            ts, gs = self._t, self._g
        with open(path, "w", encoding="utf-8", newline="\n") as f:
            f.write(CSV_HEADER + "\n")
            for a, b in zip(ts, np.atleast_1d(gs)):
                f.write(f"{float(a)!r},{float(b)!r}\n")

    def describe(self) -> str:
        """One line for plots and legends, e.g. ``'ROR 1-7 G at 6 G/s, hold 15 s'``.

        Returns
        -------
        str
            The profile's label.
        """
        return self._label

    def __repr__(self) -> str:
        return (
            f"GProfile({self._label!r}, knots={self._t.size}, "
            f"t={_fmt(self.start)}..{_fmt(self.duration)} s, "
            f"G={_fmt(float(np.min(self._g)))}..{_fmt(self.peak)}, smooth_s={self._w:g})"
        )

    def __len__(self) -> int:
        return int(self._t.size)


# --------------------------------------------------------------------------- thinning
def thin_points(t_s, gz, tol_g: float = THIN_TOL_G) -> tuple[np.ndarray, np.ndarray]:
    """Ramer-Douglas-Peucker thinning of a polyline with a vertical tolerance.

    A point is dropped when it lies within ``tol_g`` (measured in G at its own time, not
    perpendicular: t and G have different units) of the chord between the kept points
    around it. The kept polyline is a subset of the points, so it differs from the
    original polyline by at most ``tol_g`` at every t (the difference of two piecewise
    linear functions peaks at a breakpoint). First and last points are always kept.

    Parameters
    ----------
    t_s, gz : array_like
        Times (s, strictly increasing) and values (G).
    tol_g : float, optional
        Vertical tolerance, G (>= 0; 0 removes only exactly collinear points).

    Returns
    -------
    t, g : ndarray
        The kept points.
    """
    t = np.asarray(t_s, dtype=float).ravel()
    g = np.asarray(gz, dtype=float).ravel()
    tol = _positive("thin_tol_g", tol_g, allow_zero=True)
    n = t.size
    if n <= 2:
        return t.copy(), g.copy()
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        ti = t[i + 1 : j]
        chord = g[i] + (g[j] - g[i]) * (ti - t[i]) / (t[j] - t[i])
        dev = np.abs(g[i + 1 : j] - chord)
        m = int(np.argmax(dev))
        if dev[m] > tol:
            k = i + 1 + m
            keep[k] = True
            stack.append((i, k))
            stack.append((k, j))
    return t[keep], g[keep]
