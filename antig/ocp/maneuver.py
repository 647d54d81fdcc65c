"""Maneuver limits: G(t) as a decision, the most aggressive profile that keeps the margin. A
problem file with a ``[maneuver]`` section asks what G profile a pilot can fly with a given
(or co-optimised) suit while the constrained head-level pressure stays above its threshold;
this module reads no file itself, it transcribes and solves that question (keys, formulation
and measured answers: docs/maneuver-limits.md).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..model.dae import CirculationDAE, build_dae
from ..profiles import GProfile
from ..simulate import SuitSchedule, simulate
from .collocation import collocate
from .circulation import circulation_stage
from .constraint import MARGIN_TOL_MMHG, RESIM_DT_S, margin
from .blas import blas_single_thread
from .heap import solver_heap
from .ipopt import IPOPT_INFEASIBLE, IPOPT_SUCCESS, linear_solver, make_solver
from .nlp import Transcription
from .result import OptimizationResult
from .schedule import commands_from_inputs, optimal_profile, schedule_from_knots
from .settings import KINDS, SUIT_MODES, ManeuverSettings, OCPSettings, OptimizationProblem, read_maneuver
from .stage import DEGREE, effort_of, radau_matrices

__all__ = ["ManeuverSettings", "ManeuverTranscription", "read_maneuver", "build_maneuver_transcription",
           "solve_maneuver", "maneuver_summary", "KINDS", "SUIT_MODES", "time_above_s"]

#: weight of the suit effort (relative to u_max^2 T) that makes a co-optimised suit unique
COOPT_EFFORT_WEIGHT = 1e-3
#: IPOPT options over make_solver's: MUMPS's own choice of pivot order instead of METIS
#: (chosen on ror-7g), which makes MUMPS 2-3x slower on the maneuver KKT systems
#: (max-plateau at 96 intervals: 9 s instead of 22 s; max-onset at 100: 13 s instead of 21 s)
IPOPT_OPTIONS = {"ipopt.mumps_pivot_order": 7}


def time_above_s(t, gz, level_g: float) -> float:
    """Exact time (s) with G > level_g of a sampled profile (linear between samples).

    Parameters
    ----------
    t, gz : array_like
        Samples: times (s, increasing) and G (G), same length.
    level_g : float
        The level, G.

    Returns
    -------
    float
        Time above the level, s (crossings interpolated linearly).
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(gz, dtype=float) - level_g
    total = 0.0
    for k in range(t.size - 1):
        a, b, dt = d[k], d[k + 1], t[k + 1] - t[k]
        if a > 0 and b > 0:
            total += dt
        elif a > 0 or b > 0:  # one crossing: the positive part of the segment
            total += dt * max(a, b) / abs(b - a)
    return float(total)


@dataclass
class ManeuverTranscription:
    """A maneuver NLP: the :func:`~antig.ocp.collocation.collocate` Transcription with G
    as its last control, and what the maneuver adds to it.

    Attributes
    ----------
    tr : Transcription
        The collocation NLP (``tr.nlp``, bounds, index maps; ``tr.settings`` and
        ``tr.groups`` set): controls the co-optimised suit commands (one per group, kPa),
        then G; no exogenous inputs.
    ix_g : numpy.ndarray
        Indices of the N + 1 G knots in w (``tr.ix_u[-1]``, in G: the stage model does not
        scale its G control).
    ix_P : int or None
        Index of the plateau G (an extra decision, in G).
    hold_knots : numpy.ndarray
        Knot indices inside the plateau window (empty for the other kinds).
    active : numpy.ndarray
        Boolean mask of the collocation points where the path constraint holds.
    obj_ref : float
        Scale of the maximised quantity (G s, s or G).
    main_fun : casadi.Function
        w -> the maximised quantity (G s, s or G).
    """

    tr: Transcription
    ix_g: np.ndarray
    ix_P: int | None
    hold_knots: np.ndarray
    active: np.ndarray
    obj_ref: float
    main_fun: ca.Function

    @property
    def t_grid(self) -> np.ndarray:
        """The N + 1 knot times (interval boundaries), s."""
        return self.tr.t_grid

    @property
    def groups(self) -> list[list[str]]:
        """Bladder groups with one co-optimised command each (empty for a given suit)."""
        return self.tr.groups

    def g_knots(self, w) -> np.ndarray:
        """G at the N + 1 knots.

        Parameters
        ----------
        w : array_like
            A decision vector, length ``tr.n_w``.

        Returns
        -------
        numpy.ndarray
            Shape ``(N + 1,)``, G.
        """
        return np.asarray(w).ravel()[self.ix_g] * self.tr.c_scale[-1]

    def commands_kPa(self, w) -> np.ndarray | None:
        """Co-optimised commands (n_groups, N+1), kPa; None for a given suit.

        Parameters
        ----------
        w : array_like
            A decision vector, length ``tr.n_w``.

        Returns
        -------
        numpy.ndarray or None
            Shape ``(n_groups, N + 1)``, kPa, at :attr:`t_grid`.
        """
        return self.tr.commands_kPa(w)[:-1] if self.groups else None

    def initial_guess(self, x_of_t, z_of_t, g_of_t, u_of_t=None) -> np.ndarray:
        """Decision vector from trajectories (callables of t; u in kPa, per group).

        Parameters
        ----------
        x_of_t, z_of_t : callable
            t (s) -> states and algebraic variables in model units, shapes (nx,) and (nz,).
        g_of_t : callable
            t (s) -> G.
        u_of_t : callable, optional
            t (s) -> commands per group, kPa (co-optimised suit only; default 0).

        Returns
        -------
        numpy.ndarray
            Shape ``(tr.n_w,)``, scaled, clipped to the bounds
            (:meth:`Transcription.initial_guess`); a plateau starts at the lowest guessed G
            in its window.
        """
        ng = len(self.groups)

        def c_of_t(t):
            u = np.asarray(u_of_t(t), dtype=float) if (ng and u_of_t is not None) else np.zeros(ng)
            return np.append(u, g_of_t(t))

        w = self.tr.initial_guess(x_of_t, z_of_t, c_of_t)
        if self.ix_P is not None:  # the plateau guess: the lowest guess G in the window
            w[self.ix_P] = float(np.min(self.g_knots(w)[self.hold_knots]))
            w[self.ix_g[self.hold_knots]] = w[self.ix_P] / self.tr.c_scale[-1]
        return np.clip(w, self.tr.lbx, self.tr.ubx)


def build_maneuver_transcription(dae: CirculationDAE, st: OCPSettings, man: ManeuverSettings, suit,
                                 t0: float, t_end: float) -> ManeuverTranscription:
    """Collocation NLP with G(t) (and, for ``suit = "co-optimise"``, the suit) as decisions.

    The stage model is :func:`~antig.ocp.circulation.circulation_stage` with G as its
    last control; :func:`~antig.ocp.collocation.collocate` transcribes it on a uniform
    grid with the G bounds and the asymmetric rate limits as per-control bounds; this
    function fixes the first (and last) G knot, adds the plateau rows and the maneuver's
    objective (:meth:`Transcription.add_terms`). See the module notes.

    Parameters
    ----------
    dae : CirculationDAE
        Beat-averaged.
    st : OCPSettings
        Constraint, suit bounds and rate limits, intervals, tolerances.
    man : ManeuverSettings
        The maneuver: objective kind, G bounds and rate limits (G, G/s), suit mode.
    suit : {"none", "standard"} or SuitSchedule
        The given suit (ignored for co-optimisation).
    t0, t_end : float
        Horizon, s.

    Returns
    -------
    ManeuverTranscription

    Raises
    ------
    ValueError
        For a constraint signal that is not an output of ``dae``, a co-optimised suit on a
        model without bladders, or a plateau window holding fewer than 2 knots.
    """
    if st.signal not in dae.outputs:
        raise ValueError(f"unknown constraint signal {st.signal!r}")
    coopt = man.suit == "co-optimise"
    bladders = list(dae.spec.suit.bladders)
    if coopt and not bladders:
        raise ValueError(f"model {dae.spec.name} has no suit bladders to optimise")
    if coopt and st.causal:
        raise ValueError("a suit co-optimised with G as a decision cannot be held causal: set causal = False "
                         "in the settings ([suit] causal = false) or fly a given suit")
    groups = ([bladders] if st.bladders == "shared" else [[b] for b in bladders]) if coopt else []
    ng = len(groups)
    stage = circulation_stage(dae, st, groups, g_control=True, suit="none" if coopt else suit)
    N, d = int(st.intervals), DEGREE
    T = t_end - t0
    t_grid = t0 + T / N * np.arange(N + 1)  # uniform (as collocate's default)
    tau, _, _, B = radau_matrices(d)
    hk = np.diff(t_grid)
    t_col = np.array([t_grid[k] + tau[j] * hk[k] for k in range(N) for j in range(1, d + 1)])
    active = st.constraint.active(t_col)  # no above_g with G a decision (the loader refuses it)
    plateau = man.kind == "plateau"
    rate = st.rate_limit_kPa_per_s
    # the suit's effort enters with weight COOPT_EFFORT_WEIGHT / (max_kPa^2 T) (G's weight
    # in it is 0); no command smoothness
    tr = collocate(stage, t0, t_end, N, p_default=dae.p_values, x0_default=np.asarray(dae.x_rest),
                   e_default=np.zeros((0, N * d)), c_max=st.max_kPa, rate_max_per_s=rate,
                   objective="effort", smoothness=0.0, effort_weight=COOPT_EFFORT_WEIGHT,
                   c_bounds=([0.0] * ng + [man.min_g], [st.max_kPa] * ng + [man.max_g]),
                   c_rate_bounds=([-rate] * ng + [-man.max_offset_g_per_s], [rate] * ng + [man.max_onset_g_per_s]),
                   threshold=st.min_mmHg, active=active, t_grid=t_grid, extra_decisions=1 if plateau else 0)
    tr.dae, tr.settings, tr.groups = dae, st, groups
    ix_g, gs = tr.ix_u[ng], float(tr.c_scale[ng])  # G knots; G = gs w (gs = 1: G in G)
    tr.lbx[ix_g[0]] = tr.ubx[ix_g[0]] = man.start_g / gs
    if man.end_g is not None:
        tr.lbx[ix_g[-1]] = tr.ubx[ix_g[-1]] = man.end_g / gs
    w = tr.nlp["x"]
    G = w[[int(i) for i in ix_g]] * gs
    n_w = tr.n_w
    rows, linear, nonlinear = {}, np.zeros(n_w), None
    ix_P, hold_knots = None, np.zeros(0, dtype=int)
    # the maximised quantity, negated and scaled to O(1)
    if man.kind == "integral":  # trapezoid of the knots (exact for piecewise-linear G)
        cg = np.zeros(N + 1)
        cg[:-1] += 0.5 * hk
        cg[1:] += 0.5 * hk
        main = ca.dot(ca.DM(cg), G)
        obj_ref = man.max_g * T
        linear[ix_g] = -cg * gs / obj_ref
    elif man.kind == "time-above":  # Radau quadrature of the logistic step at the collocation points
        GA, GB = G[:N], G[1:]
        main = 0
        for j in range(1, d + 1):
            g_j = GA + tau[j] * (GB - GA)
            main = main + ca.dot(ca.DM(hk * B[j]), 0.5 * (1 + ca.tanh((g_j - man.level_g) / (2 * man.smooth_g))))
        obj_ref = T
        nonlinear = -main / obj_ref
    else:  # plateau: P = G at every knot of the window
        ix_P = int(tr.ix_extra[0])
        tr.lbx[ix_P], tr.ubx[ix_P] = man.min_g, man.max_g
        hold_knots = np.flatnonzero((t_grid >= man.hold_from_s - 1e-9) & (t_grid <= man.hold_to_s + 1e-9))
        if hold_knots.size < 2:
            raise ValueError(f"the plateau window [{man.hold_from_s}, {man.hold_to_s}] s holds fewer than 2 "
                             f"knots of the {T / N:.3g}-s control grid: use more intervals")
        n_h = hold_knots.size
        A = sp.coo_matrix((np.concatenate([np.full(n_h, gs), -np.ones(n_h)]),
                           (np.tile(np.arange(n_h), 2), np.concatenate([ix_g[hold_knots], np.full(n_h, ix_P)]))),
                          shape=(n_h, n_w))
        rows["plateau"] = (A, 0.0, 0.0)
        main = w[ix_P]
        obj_ref = man.max_g
        linear[ix_P] = -1.0 / obj_ref
    # smoothness: the mean over the intervals of (dG/dt / max_onset)^2, a quadratic form
    m = man.smoothness * gs**2 / (N * man.max_onset_g_per_s**2 * hk**2)
    ia, ib = ix_g[:-1], ix_g[1:]
    quad = sp.coo_matrix((np.concatenate([2 * m, 2 * m, -2 * m, -2 * m]),
                          (np.concatenate([ia, ib, ia, ib]), np.concatenate([ia, ib, ib, ia]))), shape=(n_w, n_w))
    tr.add_terms(rows=rows, quadratic=quad, linear=linear, nonlinear=nonlinear)
    return ManeuverTranscription(tr=tr, ix_g=ix_g, ix_P=ix_P, hold_knots=hold_knots, active=active,
                                 obj_ref=obj_ref, main_fun=ca.Function("main", [w], [main]))


def maneuver_summary(man: ManeuverSettings, profile: GProfile, t_end: float, objective: float) -> dict:
    """What ``result.json`` reports of the optimal G profile (from the re-simulated profile).

    Parameters
    ----------
    man : ManeuverSettings
        The maneuver settings (kind, level, limits).
    profile : GProfile
        The optimal profile (as re-simulated).
    t_end : float
        End of the horizon, s.
    objective : float
        The NLP's maximised quantity (G s, s or G).

    Returns
    -------
    dict
        ``kind``, ``objective`` and its unit, ``peak_g``, ``max_onset_g_per_s`` (the largest
        dG/dt of the re-simulated profile, sampled at 1 ms), ``max_offset_g_per_s``,
        ``integral_g_s``, ``time_above_s`` (exact, at ``level_g``; None without a level),
        ``plateau_g``, the limits, and the knots.
    """
    t0 = float(profile.knots[0][0])
    t = np.arange(t0, t_end + 5e-4, 1e-3)
    g = np.asarray(profile(t), dtype=float)
    rate = np.asarray(profile.rate(t), dtype=float)
    t_k, g_k = profile.knots
    out = {
        "kind": man.kind,
        "objective": float(objective),
        "objective_unit": {"integral": "G s", "time-above": "s", "plateau": "G"}[man.kind],
        "suit": man.suit,
        "peak_g": float(g.max()),
        "max_onset_g_per_s": float(max(rate.max(), 0.0)),
        "max_offset_g_per_s": float(max(-rate.min(), 0.0)),
        "onset_limit_g_per_s": man.max_onset_g_per_s,
        "offset_limit_g_per_s": man.max_offset_g_per_s,
        "integral_g_s": float(np.trapezoid(g, t)),
        "level_g": man.level_g,
        "time_above_s": time_above_s(t, g, man.level_g) if man.level_g is not None else None,
        "plateau_g": float(objective) if man.kind == "plateau" else None,
        "hold_from_s": man.hold_from_s,
        "hold_to_s": man.hold_to_s,
        "profile_smooth_s": profile.smooth_s,
        "t_knots_s": [float(v) for v in t_k],
        "g_knots": [float(v) for v in g_k],
    }
    return out


def solve_maneuver(op, verbose: bool = False):
    """Solve a maneuver-limit problem; the result is an :class:`antig.ocp.result.OptimizationResult`.

    ``result.problem.problem.profile`` is the optimal G profile (the one re-simulated),
    ``result.maneuver`` the summary of :func:`maneuver_summary`, ``objective`` the maximised
    quantity, and the baselines are the optimal G profile flown with no suit and with the
    standard valve.

    Parameters
    ----------
    op : antig.ocp.settings.OptimizationProblem
        With ``op.maneuver`` set.
    verbose : bool
        Print progress and IPOPT's log.

    Returns
    -------
    antig.ocp.result.OptimizationResult
        Commands in kPa, margins in mmHg, times in s; status ``"optimal"``,
        ``"infeasible"`` or ``"solver-failure"``.
    """
    say = print if verbose else (lambda *a, **k: None)
    prob, st, man = op.problem, op.settings, op.maneuver
    t_all = time.perf_counter()
    dae = build_dae(prob.model, "beat-averaged")
    t0, t_end = float(prob.profile.knots[0][0]), float(prob.t_end_s)
    coopt = man.suit == "co-optimise"
    given = "standard" if coopt else prob.suit  # initial guess: the guess profile, given suit (or the valve)
    say(f"antig solve: {prob.name}: maneuver {man.kind}, suit {man.suit}, {st.signal} >= {st.min_mmHg} mmHg, "
        f"{st.intervals} intervals, t {t0}-{t_end} s")
    guess = simulate(dae, prob.profile, suit=given, pressure_breathing=prob.pressure_breathing,
                     t_end=t_end, dt=RESIM_DT_S)

    def interp(arr):
        return lambda t: np.array([np.interp(t, guess.t, arr[:, i]) for i in range(arr.shape[1])])

    tb = time.perf_counter()
    mt = build_maneuver_transcription(dae, st, man, prob.suit, t0, t_end)
    tr = mt.tr
    S = make_solver(tr, verbose, options=IPOPT_OPTIONS)
    build_s = time.perf_counter() - tb
    u_guess = None
    if coopt:
        c_std = commands_from_inputs(dae, prob.profile, "standard", prob.pressure_breathing, guess.t)
        bl = list(dae.spec.suit.bladders)

        def u_guess(t):
            return [min(np.interp(t, guess.t, c_std[bl.index(grp[0])]), st.max_kPa) for grp in mt.groups]
    w0 = mt.initial_guess(interp(guess.x), interp(guess.z), lambda t: float(prob.profile(t)), u_guess)
    say(f"  NLP: {tr.n_w} variables, {tr.n_g} constraints, built in {build_s:.2f} s; solving...")
    ts = time.perf_counter()
    with solver_heap(), blas_single_thread():
        sol = S(x0=w0, p=tr.p_default, lbx=tr.lbx, ubx=tr.ubx, lbg=tr.lbg, ubg=tr.ubg)
    stats = S.stats()
    rstat = stats.get("return_status", "?")
    solver = {"name": "ipopt", "linear_solver": linear_solver(), "return_status": rstat,
              "success": bool(stats.get("success", False)), "iterations": int(stats.get("iter_count", -1)),
              "build_time_s": build_s, "solve_time_s": None, "intervals": st.intervals,
              "transcription": "collocation (G knots as a control, antig.ocp.collocation.collocate)",
              "derivatives": tr.resolved_derivatives(st.derivatives), "n_variables": tr.n_w, "n_constraints": tr.n_g}
    say(f"  IPOPT: {rstat} after {solver['iterations']} iterations in {time.perf_counter() - ts:.1f} s")
    w = np.array(sol["x"]).ravel()

    def realise(wv):
        prof = optimal_profile(mt.t_grid, mt.g_knots(wv))
        if coopt:
            U = mt.commands_kPa(wv)
            cmds = {b: np.maximum(U[i], 0.0) for i, grp in enumerate(mt.groups) for b in grp}
            sched = schedule_from_knots(tr.t_grid, cmds)
            suit_used = sched
        else:
            suit_used = prob.suit
        r = simulate(dae, prof, suit=suit_used, pressure_breathing=prob.pressure_breathing,
                     t_end=t_end, dt=RESIM_DT_S)
        if not coopt:  # the given suit's commands, sampled on the re-simulation grid
            c = commands_from_inputs(dae, prof, prob.suit, prob.pressure_breathing, r.t)
            cmds = {b: c[i] for i, b in enumerate(dae.spec.suit.bladders)}
            sched = prob.suit if isinstance(prob.suit, SuitSchedule) else schedule_from_knots(r.t, cmds, str(prob.suit))
        return prof, cmds, sched, r

    status = "optimal" if rstat in IPOPT_SUCCESS else ("infeasible" if rstat in IPOPT_INFEASIBLE else "solver-failure")
    prof, cmds, sched, resim = realise(w)
    m, tm = margin(resim, st)
    say(f"  re-simulated: min margin {m:.2f} mmHg at {tm:.2f} s")
    backoff = 0.0
    for _ in range(3):
        if status != "optimal" or m >= -MARGIN_TOL_MMHG:
            break
        backoff += -m + 0.1
        # the threshold lives in the bounds of the path rows: the same NLP and solver
        lbg_b, ubg_b = tr.signal_bounds(st.min_mmHg + backoff, mt.active)
        with solver_heap(), blas_single_thread():
            solb = S(x0=w, p=tr.p_default, lbx=tr.lbx, ubx=tr.ubx, lbg=lbg_b, ubg=ubg_b)
        stb = S.stats()
        solver["iterations"] += int(stb.get("iter_count", 0))
        solver["return_status"] = stb.get("return_status", "?")
        if stb.get("return_status") not in IPOPT_SUCCESS:
            break
        w = np.array(solb["x"]).ravel()
        prof, cmds, sched, resim = realise(w)
        m, tm = margin(resim, st)
        say(f"  back-off {backoff:.2f} mmHg: re-simulated min margin {m:.2f} mmHg at {tm:.2f} s")
    solver["backoff_mmHg"] = backoff
    solver["solve_time_s"] = time.perf_counter() - ts
    objective = float(mt.main_fun(w))
    summary = maneuver_summary(man, prof, t_end, objective)
    # baselines: the optimal maneuver flown with no suit and with the standard valve
    base_res, baselines = {}, {}
    for name in ("none", "standard"):
        r = simulate(dae, prof, suit=name, pressure_breathing=prob.pressure_breathing, t_end=t_end, dt=RESIM_DT_S)
        c = commands_from_inputs(dae, prof, name, prob.pressure_breathing, r.t)
        mb, tmb = margin(r, st)
        base_res[name] = r
        baselines[name] = {"objective": objective, "effort_kPa2_s": effort_of(r.t, c),
                           "min_margin_mmHg": mb, "t_min_margin_s": tmb}
    solver["total_s"] = time.perf_counter() - t_all
    t_r = resim.t
    t_c = mt.t_grid if coopt else t_r
    eff = effort_of(t_r, np.vstack([np.interp(t_r, t_c, cmds[b]) for b in dae.spec.suit.bladders]))
    solved = OptimizationProblem(replace(prob, profile=prof), st, man)
    say(f"  {man.kind}: {objective:.4g} {summary['objective_unit']}; peak {summary['peak_g']:.2f} G, "
        f"max onset {summary['max_onset_g_per_s']:.2f} G/s")
    return OptimizationResult(
        status=status, problem=solved, t_knots=t_c, commands_kPa=cmds, schedule=sched, resim=resim,
        objective=objective, effort_kPa2_s=eff, min_margin_mmHg=m, t_min_margin_s=tm,
        baselines=baselines, baseline_results=base_res, solver=solver, violation=None,
        maneuver=summary,
    )


def settings_dict(man: ManeuverSettings) -> dict:
    """The settings as a plain dict (for reports).

    Parameters
    ----------
    man : ManeuverSettings
        The settings.

    Returns
    -------
    dict
        Field name -> value (units in the names).
    """
    return asdict(man)
