"""Suit-schedule design: :class:`ProtectionOCP` builds a problem's NLP once (on the clock
its fidelity needs) and solves and re-solves it, with the strategies that make cold
solves reliable (valve-width homotopy, mesh sequence, smoothness continuation, back-off,
the elastic report); :func:`solve_problem` solves any optimisation problem file
(docs/optimisation.md)."""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..model.dae import VALVE_WIDTH_MMHG, VALVE_WIDTH_PARAM, CirculationDAE, build_dae
from ..model.variants import variant_dae
from ..profiles import GProfile
from ..simulate import SimulationResult, read_suit_csv, simulate
from .causal import causal_upper_bounds
from .circulation import build_time_transcription, opening_g
from .constraint import MARGIN_TOL_MMHG, RESIM_DT_S, margin
from .blas import blas_single_thread
from .heap import solver_heap
from .ipopt import IPOPT_BAD_OPTION, IPOPT_INFEASIBLE, IPOPT_SUCCESS, linear_solver, make_solver
from .maneuver import solve_maneuver
from .nlp import Transcription
from .objectives import objective as objective_kind
from .phase import PARAMS_MESSAGE, build_phase_transcription
from .progress import IterationPrinter
from .result import OptimizationResult
from .schedule import commands_from_inputs, schedule_from_knots
from .settings import (INITIAL_GUESSES, OBJECTIVE_UNITS, OCPSettings, OptimizationProblem, is_optimisation,
                       load_optimization_problem)
from .stage import U_SCALE_KPA, effort_of
from .valve_law import analyse as analyse_valve_law

__all__ = ["ProtectionOCP", "build_transcription", "solve", "solve_problem", "local_backoff", "HOMOTOPY_START",
           "HOMOTOPY_FACTOR", "HOMOTOPY_RETRIES", "HOMOTOPY_STEP_MAX_ITER", "MESH_SEQUENCE_MIN_INTERVALS"]

#: valve-width homotopy (ProtectionOCP.solve): the first NLP smooths the venous valves over
#: HOMOTOPY_START times the model's opening width, each warm-started step shrinks it by
#: HOMOTOPY_FACTOR towards the model's; a step that fails is retried halfway (geometrically)
#: HOMOTOPY_RETRIES times, then the homotopy stops at the narrowest width that converged
HOMOTOPY_START = 4.0
HOMOTOPY_FACTOR = 0.7
HOMOTOPY_RETRIES = 2
#: IPOPT iteration cap of one warm homotopy step (converged steps take 10-11 iterations on
#: gor-9g-bladders; a failing one would otherwise run to max_iter)
HOMOTOPY_STEP_MAX_ITER = 100
#: mesh sequencing (``[solver] mesh_sequence``, off unless a problem asks): a cold solve
#: on at least twice this many intervals first solves on half as many (recursively), so
#: the coarsest grid has 40-79 intervals; halving exactly makes the sequences nested. It
#: saves fine-grid iterations on problems with one optimum, and can reach a worse one on
#: problems with several (docs/optimisation.md#mesh-sequence)
MESH_SEQUENCE_MIN_INTERVALS = 40


def build_transcription(dae: CirculationDAE, profile: GProfile, settings: OCPSettings,
                        t0: float, t_end: float, elastic: bool = False,
                        elastic_effort_weight: float = 1e-4, g_as_decision: bool = False,
                        g_bounds: tuple[float, float] = (-3.0, 12.0),
                        parallelization: str = "serial", clock: str = "auto") -> Transcription:
    """Build the parametric collocation NLP of a suit-schedule problem (module notes).

    Parameters
    ----------
    dae : CirculationDAE
        Beat-averaged, or pulsatile (then :func:`antig.ocp.phase.build_phase_transcription`).
    profile : GProfile
        G(t): the default of the G samples (or their initial guess with ``g_as_decision``).
    settings : OCPSettings
        The constraint (signal, threshold in mmHg, from_s, above_g), the objective, the
        command bounds (kPa, kPa/s), the bladder grouping, the number of intervals and the
        transcription.
    t0, t_end : float
        Horizon, s.
    elastic : bool
        Add slacks on the path constraint and minimise the peak violation (then its
        integral, then a tiny effort) instead of the objective.
    elastic_effort_weight : float
        Weight of that tiny effort (see :func:`collocate`).
    g_as_decision : bool
        G at the collocation points becomes a decision (``tr.ix_e``, symbol ``tr.E``),
        bounded by ``g_bounds`` (the maneuver-limit problems make G a control instead:
        ``circulation_stage(..., g_control=True)``).
    g_bounds : tuple of float
        (lowest, highest) G of the G decisions, G; used only with ``g_as_decision``.
    parallelization : str
        ``Function.map`` mode over the collocation points, passed to :func:`collocate`.
    clock : {"auto", "time"}
        The independent variable. "auto": the cardiac phase for a pulsatile DAE (G not a
        decision), time otherwise. "time": a fixed time grid for either fidelity; on the
        pulsatile fidelity that is the path the phase clock replaced, kept as the
        benchmark's baseline (it does not converge on the 30-s problem:
        docs/optimisation.md, "Pulsatile problems").

    Returns
    -------
    Transcription
        With ``dae``, ``profile``, ``settings`` and ``groups`` set; one command per group
        (``"shared"``: one group of all bladders). For a pulsatile DAE (G not a decision)
        and ``clock`` "auto", a :class:`antig.ocp.phase.PhaseTranscription`.

    Raises
    ------
    ValueError
        If the model has no suit bladders or no resting state, or from
        :func:`circulation_stage` (an unknown signal, a DAE input with no role); for a
        ``clock`` other than "auto" or "time".
    """
    if clock not in ("auto", "time"):
        raise ValueError(f"clock {clock!r} is not 'auto' or 'time'")
    if dae.fidelity == "pulsatile" and not g_as_decision and clock == "auto":
        # the beat is the clock (antig.ocp.phase: why)
        return build_phase_transcription(dae, profile, settings, t0, t_end, elastic=elastic,
                                         elastic_effort_weight=elastic_effort_weight,
                                         parallelization=parallelization)
    return build_time_transcription(dae, profile, settings, t0, t_end, elastic=elastic,
                                    elastic_effort_weight=elastic_effort_weight, g_as_decision=g_as_decision,
                                    g_bounds=g_bounds, parallelization=parallelization)


class ProtectionOCP:
    """One optimisation problem with its NLP built once; solve and re-solve variants.

    Examples
    --------
    >>> ocp = ProtectionOCP(load_optimization_problem("ror-7g", overrides={"solver.intervals": 60}))
    >>> res0 = ocp.solve()                                              # doctest: +SKIP
    >>> res1 = ocp.solve(params={"walls.arteries.A": 0.85}, warm_start=res0)  # doctest: +SKIP
    >>> res2 = ocp.solve(profile=new_profile_same_horizon, warm_start=res0)    # doctest: +SKIP

    Parameters
    ----------
    problem : OptimizationProblem or str or Path
        A loaded problem, or a problem file / shipped name.
    intervals : int, optional
        Overrides ``[solver] intervals``.
    free : tuple of str
        Further model numbers to make NLP parameters (``build_dae(..., free=...)``).
    verbose : bool
        Progress lines and IPOPT's log.
    dae : CirculationDAE, optional
        A prebuilt beat-averaged DAE of the model to use instead of building one (its
        ``p_values`` and ``x_rest`` are the nominal ones).

    Notes
    -----
    ``solve(params=..., profile=...)`` changes only the NLP parameter vector (model
    parameters, the resting initial state and references recomputed for them, the G and pressure-breathing
    samples), so no rebuild; a different horizon, grid, bladder grouping, objective kind
    or smoothness needs a new ``ProtectionOCP``. The threshold, back-off and active set of
    the path constraint live in the constraint bounds. A cold solve goes through the
    venous-valve width homotopy (:meth:`_valve_homotopy`) when ``[solver] homotopy`` asks
    for it, or after a failure with the default ``"auto"``; the venous valves' opening
    width (``valves.width``) is an NLP parameter for that.

    Mesh sequence (``[solver] mesh_sequence = true``, beat-averaged problems of at
    least ``2 * MESH_SEQUENCE_MIN_INTERVALS`` intervals: :attr:`sequenced`): a cold solve
    first solves :meth:`coarse`, the same problem on half the intervals (itself
    sequenced), and starts from the re-simulation of its optimal schedule. Warm re-solves
    do not use it.

    Smoothness continuation (``[objective] smoothness_continuation``, beat-averaged
    problems: :attr:`continued`): a cold solve first solves :meth:`smoother`, the same
    problem with the last, smallest continuation weight (itself continued from the larger
    ones), and starts from the re-simulation of its optimal schedule.
    """

    def __init__(self, problem, intervals: int | None = None, free: tuple[str, ...] = (),
                 verbose: bool = False, dae: CirculationDAE | None = None):
        op = problem if is_optimisation(problem) else load_optimization_problem(problem, intervals)
        if intervals is not None and op.settings.intervals != intervals:
            if isinstance(intervals, bool) or not isinstance(intervals, int) or not 2 <= intervals <= 5000:
                raise ValueError(f"intervals must be an integer in [2, 5000], got {intervals!r}")
            op = OptimizationProblem(op.problem, replace(op.settings, intervals=int(intervals)))
        self.problem = op
        self.verbose = verbose
        prob, st = op.problem, op.settings
        tb = time.perf_counter()
        # dae: a prebuilt beat-averaged DAE of the model (antig.sensitivity passes one whose
        # parameters include the autoregulation references)
        # the venous valves' opening width is always an NLP parameter: the valve-width
        # homotopy of solve() changes it without a rebuild
        self.dae = dae if dae is not None else build_dae(prob.model, prob.fidelity,
                                                         free=tuple(dict.fromkeys((*free, VALVE_WIDTH_PARAM))))
        self.t0 = float(prob.profile.knots[0][0])
        self.t_end = float(prob.t_end_s)
        self.transcription = build_transcription(self.dae, prob.profile, st, self.t0, self.t_end)
        self.linear_solver = linear_solver()
        self._solvers: dict = {}
        self._elastic = None
        self.sequenced = (st.mesh_sequence and self.dae.fidelity == "beat-averaged"
                          and st.intervals >= 2 * MESH_SEQUENCE_MIN_INTERVALS)
        if self.sequenced and self.transcription.start_compile(st.derivatives, verbose):
            # a cold solve starts on the coarse levels (below COMPILE_FROM_INTERVALS they
            # run on CasADi's virtual machine): gcc compiles this level's point derivatives
            # on the other core meanwhile, and the IPOPT Function is built when this level
            # is first solved (solver_function adds that time to build_s)
            self._deferred_build = True
        else:
            self._deferred_build = False
            self.solver_function(warm=False)
        # (the problem-file loader refuses both; settings made in Python with both get the
        # mesh sequence, whose coarsest level is then continued)
        self.continued = (bool(st.smoothness_continuation) and self.dae.fidelity == "beat-averaged"
                          and not self.sequenced)
        self.build_s = time.perf_counter() - tb

    def coarse(self) -> "ProtectionOCP | None":
        """The mesh sequence's next level: this problem on half the intervals (or None).

        Built anew at each call (a cold solve builds it, takes its optimum as the seed
        and lets it go, so its NLP does not hold memory during this grid's solve; a
        3000-interval problem's levels together hold about as much as the problem itself).

        Returns
        -------
        ProtectionOCP or None
            On ``(N + 1) // 2`` intervals, sharing this problem's DAE; None when this
            problem is not sequenced (:attr:`sequenced`).
        """
        if not self.sequenced:
            return None
        st = self.problem.settings
        return ProtectionOCP(OptimizationProblem(self.problem.problem, replace(st, intervals=(st.intervals + 1) // 2)),
                             verbose=self.verbose, dae=self.dae)

    def smoother(self) -> "ProtectionOCP | None":
        """The smoothness continuation's previous step: this problem with the last weight of
        ``[objective] smoothness_continuation`` (itself continued from the weights before it).

        Built anew at each call, like :meth:`coarse`.

        Returns
        -------
        ProtectionOCP or None
            On the same grid with ``smoothness`` = the last continuation weight, sharing
            this problem's DAE; None when this problem is not continued
            (:attr:`continued`).
        """
        if not self.continued:
            return None
        st = self.problem.settings
        *rest, w = st.smoothness_continuation
        return ProtectionOCP(OptimizationProblem(self.problem.problem,
                                                 replace(st, smoothness=w, smoothness_continuation=tuple(rest))),
                             verbose=self.verbose, dae=self.dae)

    def _say(self, *a):
        if self.verbose:
            print(*a, flush=True)

    def solver_function(self, warm: bool, max_iter: int | None = None) -> "object":
        """The IPOPT Function (cold or warm-start options), built once and cached.

        Parameters
        ----------
        warm : bool
            Warm-start options (IPOPT starts from given primal and dual values).
        max_iter : int, optional
            IPOPT's iteration limit (default the problem's ``[solver] max_iter``).

        Returns
        -------
        casadi.Function
            The ``nlpsol`` Function for :attr:`transcription` with the current linear solver.
        """
        key = (warm, self.linear_solver, max_iter)
        if key not in self._solvers:
            opts = None if max_iter is None else {"ipopt.max_iter": int(max_iter)}
            tb = time.perf_counter()
            self._solvers[key] = make_solver(self.transcription, self.verbose, warm_start=warm,
                                             linear=self.linear_solver, progress=self._progress(), options=opts)
            if getattr(self, "_deferred_build", False):
                # the first IPOPT Function of a deferred build (the compile wait and nlpsol)
                self._deferred_build = False
                self.build_s += time.perf_counter() - tb
        return self._solvers[key]

    def _progress(self):
        """The per-iteration progress printer (one per ProtectionOCP), or None when quiet."""
        if not self.verbose:
            return None
        if getattr(self, "_printer", None) is None:
            tr = self.transcription
            self._printer = IterationPrinter(tr.n_w, tr.n_g, int(tr.nlp["p"].numel()), np.zeros(tr.n_g),
                                             np.zeros(tr.n_g),
                                             # the NLP objective is scaled: effort by J_ref,
                                             # the peak by the command scale
                                             objective_scale=(U_SCALE_KPA if objective_kind(self.problem.settings.objective).peak
                                                              else tr.J_ref),
                                             unit=OBJECTIVE_UNITS.get(self.problem.settings.objective, ""),
                                             every_s=0.5)
        return self._printer

    def call_solver(self, S, tr, P, lbg, ubg, w0, lam_g=None, lam_x=None):
        """One IPOPT call of ``S`` on ``tr`` (progress printer, heap, timings).

        Parameters
        ----------
        S : casadi.Function
            The solver (:meth:`solver_function`).
        tr : Transcription
            Its NLP.
        P : numpy.ndarray
            The parameter vector.
        lbg, ubg : numpy.ndarray
            Constraint bounds (threshold, back-off and active set).
        w0 : numpy.ndarray
            The primal start.
        lam_g, lam_x : numpy.ndarray, optional
            The dual start (a warm start).

        Returns
        -------
        solution : dict
            ``w``, ``lam_g``, ``lam_x``, ``p``, ``f`` (scaled), ``lbg``, ``ubg`` (numpy).
        stats : dict
            IPOPT's statistics plus ``cpu_s``.
        wall_s : float
            The call's wall time, s.
        """
        if getattr(self, "_printer", None) is not None and tr is self.transcription:
            self._printer.start(lbg, ubg)
        args = dict(x0=w0, p=P, lbx=tr.lbx, ubx=tr.ubx, lbg=lbg, ubg=ubg)
        if lam_g is not None:
            args.update(lam_g0=lam_g, lam_x0=lam_x)
        ts, cs = time.perf_counter(), time.process_time()
        with solver_heap(), blas_single_thread():
            sol = S(**args)
        st = dict(S.stats())
        st["cpu_s"] = time.process_time() - cs
        return {"w": np.array(sol["x"]).ravel(), "lam_g": np.array(sol["lam_g"]).ravel(),
                "lam_x": np.array(sol["lam_x"]).ravel(), "p": np.asarray(P, dtype=float).copy(),
                "f": float(sol["f"]),
                "lbg": np.asarray(lbg, dtype=float).copy(), "ubg": np.asarray(ubg, dtype=float).copy()}, st, time.perf_counter() - ts

    def _valve_homotopy(self, dae, P, lbg, ubg, w0):
        """Solve through a homotopy in the venous valves' opening width.

        The smooth diode of a venous valve bends over its opening width (0.5 mmHg in the
        reference model); at 9 G the leg valves sit in that bend (0.01-0.25 mmHg across
        them while blood pools), and IPOPT's iterates stall there with collocation
        residuals in the leg-vein rows. Wider valves make the same NLP benign: the first
        step solves it cold at ``HOMOTOPY_START`` times the model's width, each further step
        warm-starts from the last optimum at ``HOMOTOPY_FACTOR`` times the width, down to the
        model's. A failed step is retried halfway (geometric mean of the widths) up to
        ``HOMOTOPY_RETRIES`` times; then the homotopy stops at the narrowest width that
        converged (``solver.valve_width_mmHg`` of the result says which; the baselines and the
        re-simulation that measures the margin always use the model's valves).

        Parameters
        ----------
        dae : CirculationDAE
            The model of this solve (its ``p_values`` give the model's width).
        P : numpy.ndarray
            NLP parameter vector at the model's width.
        lbg, ubg : numpy.ndarray
            Constraint bounds.
        w0 : numpy.ndarray
            Cold initial guess.

        Returns
        -------
        nlp_sol : dict
            The solution of the last converged step (of the first step if none converged).
        stats : dict
            Its IPOPT statistics.
        solve_s : float
            Wall time of all steps, s.
        P : numpy.ndarray or None
            The parameter vector of that solution (None when no step converged).
        steps : list of dict
            Per step: ``valve_width_mmHg``, ``return_status``, ``iterations``, ``objective``
            (the NLP's, in the objective's unit) and ``cpu_s``.
        """
        tr = self.transcription
        nominal = float(dae.p_values[dae.index("p", VALVE_WIDTH_PARAM)])

        def at(width):
            v = variant_dae(dae, {VALVE_WIDTH_PARAM: width})
            Pw = P.copy()
            Pw[tr.ix_p_model] = v.p_values
            Pw[tr.ix_p_x0] = v.x_rest
            return Pw

        steps, total = [], 0.0

        def step(S, width, *start):
            nonlocal total
            Pw = at(width)
            sol, stats, dt = self.call_solver(S, tr, Pw, lbg, ubg, *start)
            total += dt
            rs = stats.get("return_status", "?")
            steps.append({"valve_width_mmHg": width, "return_status": rs,
                          "iterations": int(stats.get("iter_count", 0)), "objective": sol["f"] * tr.J_ref,
                          "cpu_s": stats["cpu_s"]})
            self._say(f"  valve-width homotopy: {width:.3g} mmHg: {rs} after {steps[-1]['iterations']} iterations, "
                      f"NLP objective {steps[-1]['objective']:.6g}")
            return sol, stats, Pw, rs in IPOPT_SUCCESS

        width = HOMOTOPY_START * nominal
        sol, stats, Pw, ok = step(self.solver_function(warm=False), width, w0)
        if not ok:
            return sol, stats, total, None, steps
        best = (width, sol, stats, Pw)
        Sw = self.solver_function(warm=True, max_iter=HOMOTOPY_STEP_MAX_ITER)
        target, retries = max(width * HOMOTOPY_FACTOR, nominal), 0
        while best[0] > nominal:
            b = best[1]
            sol, stats, Pw, ok = step(Sw, target, b["w"], b["lam_g"], b["lam_x"])
            if ok:
                best, retries = (target, sol, stats, Pw), 0
                target = max(target * HOMOTOPY_FACTOR, nominal)
            elif retries < HOMOTOPY_RETRIES:
                retries += 1
                target = math.sqrt(best[0] * target)
            else:
                break
        return best[1], best[2], total, best[3], steps

    def baselines(self, dae, profile) -> tuple[dict, dict]:
        """No suit and standard valve on ``profile``: (summaries, simulations).

        Parameters
        ----------
        dae : CirculationDAE
            The model (with the parameter values of the solve).
        profile : GProfile
            G(t).

        Returns
        -------
        summaries : dict of str to dict
            ``"none"`` and ``"standard"``: ``objective`` (effort plus smoothness term,
            kPa^2 s), ``effort_kPa2_s``, ``min_margin_mmHg`` and ``t_min_margin_s`` (s).
        simulations : dict of str to SimulationResult
            The two simulations (dt 0.01 s).
        """
        prob, st = self.problem.problem, self.problem.settings
        base_res, baselines = {}, {}
        for name in ("none", "standard"):
            r = simulate(dae, profile, suit=name, pressure_breathing=prob.pressure_breathing,
                         t_end=self.t_end, dt=RESIM_DT_S)
            c = commands_from_inputs(dae, profile, name, prob.pressure_breathing, r.t)
            m, tm = margin(r, st)
            eff = effort_of(r.t, c)
            du = np.diff(c, axis=1) / np.diff(r.t)
            smooth = st.smoothness * float(np.mean(np.sum(du**2 * np.diff(r.t), axis=1)))
            base_res[name] = r
            baselines[name] = {"objective": eff + smooth, "effort_kPa2_s": eff,
                               "min_margin_mmHg": m, "t_min_margin_s": tm}
            self._say(f"  baseline {name}: effort {eff:.1f} kPa^2 s, min margin {m:.2f} mmHg at {tm:.2f} s")
        return baselines, base_res

    def solve(self, params: dict[str, float] | None = None, profile: GProfile | None = None,
              warm_start=None, backoff: bool = True, initial_guess=None, elastic: bool = True,
              _baselines=None) -> OptimizationResult:
        """Solve for model parameter values ``params`` and G profile ``profile``.

        Parameters
        ----------
        params : dict, optional
            ``dae.p_names`` -> value (e.g. ``{"walls.arteries.A": 0.85}``); the resting
            initial state, ``reflex.p_set`` and the resting references follow
            (:func:`antig.model.variants.variant_dae`).
        profile : GProfile, optional
            A new G(t) on the same horizon (default the problem's).
        warm_start : OptimizationResult or dict, optional
            A previous result (or its ``nlp_solution``): IPOPT starts from its primal and
            dual solution. Default: cold start from the standard-valve simulation.
        backoff : bool
            When the re-simulated margin is below -0.5 mmHg, raise the NLP threshold by the
            shortfall and re-solve (warm), at most 3 times.
        initial_guess : "standard" or "none" or SuitSchedule or path, optional
            The schedule whose simulation starts a cold solve (default ``[solver]
            initial_guess``); a path is read as a schedule CSV (e.g. another grid's
            ``schedule.csv``). Ignored with ``warm_start``. With a mesh sequence
            (:meth:`coarse`), "standard" and "none" start the coarsest level; a
            schedule starts this grid (no sequence). Likewise with a smoothness
            continuation (:meth:`smoother`): they start its largest weight.
        elastic : bool
            When the solve is not optimal, re-solve with slack on the path constraint to
            report the smallest achievable violation (the mesh sequence's coarse levels
            skip it: they only seed the next level).

        Returns
        -------
        OptimizationResult
            Never raises for an infeasible problem: status "infeasible" with the smallest
            achievable peak violation in ``violation``.

        Raises
        ------
        ValueError
            For ``params`` on a pulsatile problem, or (pulsatile) a ``profile`` other than
            the problem's: the phase clock's NLP is built for its profile and model.
        """
        prob, st = self.problem.problem, self.problem.settings
        tr = self.transcription
        profile = prob.profile if profile is None else profile
        t_all = time.perf_counter()
        params = dict(params or {})
        if params and self.dae.fidelity == "pulsatile":
            raise ValueError(PARAMS_MESSAGE)
        dae = variant_dae(self.dae, params) if params else self.dae
        if st.causal:
            # the commands' causal bounds follow the G of this solve (antig.ocp.causal)
            tr.ubx = causal_upper_bounds(tr, profile, opening_g(st, dae), st.ready_kPa)
        P = tr.parameter_vector(params=None, profile=profile)
        P[tr.ix_p_model] = dae.p_values
        P[tr.ix_p_x0] = tr.initial_state(dae.x_rest)
        active = tr.active_mask(None if tr.ix_p_e is None else P[tr.ix_p_e][0])
        # _baselines: the finer level of a mesh sequence passes its own (same profile)
        baselines, base_res = self.baselines(dae, profile) if _baselines is None else _baselines
        std = base_res["standard"]
        if dae.fidelity == "pulsatile":
            # every simulation starts from the periodic 1-G state its suit-off warm-up
            # reaches (antig.simulate.simulate): so does the NLP, to match the re-simulation
            P[tr.ix_p_x0] = tr.initial_state(std.x[0])
        bl = list(dae.spec.suit.bladders)
        guess = st.initial_guess if initial_guess is None else initial_guess
        if isinstance(guess, (str, Path)) and str(guess) not in INITIAL_GUESSES:
            guess = read_suit_csv(guess, tuple(bl))
        sequence = []  # the mesh sequence's coarser levels, or the continuation's smoother steps
        # both start from the generic guesses; a given schedule seeds this problem itself
        if warm_start is None and (self.sequenced or self.continued) and isinstance(guess, str):
            # mesh sequence: the optimum on half the intervals, re-simulated, starts this
            # grid (its IPOPT iterations are fewer than a cold start's, ~20 against ~60);
            # smoothness continuation: the optimum with the next larger smoothness weight
            prior = self.coarse() if self.sequenced else self.smoother()
            key = "mesh_sequence" if self.sequenced else "smoothness_continuation"
            self._say(f"  mesh sequence: {prior.transcription.N} intervals first" if self.sequenced else
                      f"  smoothness continuation: smoothness {prior.problem.settings.smoothness:g} first")
            rc = prior.solve(params=params, profile=profile, backoff=False, initial_guess=guess,
                             elastic=False, _baselines=(baselines, base_res))
            step = ({"intervals": rc.solver["intervals"]} if self.sequenced else
                    {"smoothness": prior.problem.settings.smoothness, "objective": rc.objective})
            del prior
            inner = rc.solver[key]
            # a step's own iterations and time: its result counts the steps before it too
            sequence = [*inner, {**step, "status": rc.status, "return_status": rc.solver["return_status"],
                                 "iterations": rc.solver["iterations"] - sum(e["iterations"] for e in inner),
                                 "solve_time_s": rc.solver["solve_time_s"] - sum(e["solve_time_s"] for e in inner),
                                 "effort_kPa2_s": rc.effort_kPa2_s, "min_margin_mmHg": rc.min_margin_mmHg}]
        if sequence and sequence[-1]["status"] == "optimal":
            seed = rc.schedule
            g_res = rc.resim  # the simulation of that schedule, on the same 0.01-s grid
            del rc  # its NLP and solver go with it
        else:  # no sequence, or its coarse level failed: the problem's own initial guess
            seed = guess
            g_res = (base_res[guess] if isinstance(guess, str) else
                     simulate(dae, profile, suit=guess, pressure_breathing=prob.pressure_breathing,
                              t_end=self.t_end, dt=RESIM_DT_S))

        def interp(arr):
            return lambda t: np.array([np.interp(t, g_res.t, arr[:, i]) for i in range(arr.shape[1])])

        c_guess = commands_from_inputs(dae, profile, seed, prob.pressure_breathing, g_res.t)

        def u_guess(t):
            return [np.interp(t, g_res.t, c_guess[bl.index(g[0])]) for g in tr.groups]

        lbg, ubg = tr.signal_bounds(st.min_mmHg, active)
        self._say(f"  NLP: {tr.n_w} variables, {tr.n_g} constraints; solving...")
        homotopy_steps = []
        iterations, cpu_s = 0, 0.0
        can_homotopy = dae.fidelity == "beat-averaged" and VALVE_WIDTH_PARAM in dae.p_names
        if warm_start is not None:
            ws = warm_start.nlp_solution if isinstance(warm_start, OptimizationResult) else warm_start
            S = self.solver_function(warm=True)
            nlp_sol, stats, solve_s = self.call_solver(S, tr, P, lbg, ubg, ws["w"], ws["lam_g"], ws["lam_x"])
            iterations, cpu_s = int(stats.get("iter_count", 0)), stats["cpu_s"]
        else:
            w0 = tr.initial_guess(interp(g_res.x), interp(g_res.z), u_guess, P)
            solve_s = 0.0
            if st.homotopy != "valve-width" or not can_homotopy:
                S = self.solver_function(warm=False)
                nlp_sol, stats, solve_s = self.call_solver(S, tr, P, lbg, ubg, w0)
                if stats.get("return_status") in IPOPT_BAD_OPTION and self.linear_solver != "mumps":
                    self._say(f"  IPOPT {stats.get('return_status')} with {self.linear_solver}: falling back to MUMPS")
                    self.linear_solver = "mumps"
                    S = self.solver_function(warm=False)
                    nlp_sol, stats, solve_s = self.call_solver(S, tr, P, lbg, ubg, w0)
                iterations, cpu_s = int(stats.get("iter_count", 0)), stats["cpu_s"]
                rs = stats.get("return_status", "?")
                if rs not in IPOPT_SUCCESS and rs not in IPOPT_INFEASIBLE and st.homotopy == "auto" and can_homotopy:
                    self._say(f"  IPOPT: {rs} after {iterations} iterations: re-solving through the "
                              "valve-width homotopy")
                    homotopy_steps.append({"valve_width_mmHg": float(P[tr.ix_p_model][dae.index("p", VALVE_WIDTH_PARAM)]),
                                           "return_status": rs, "iterations": iterations,
                                           "objective": nlp_sol["f"] * tr.J_ref})
            if st.homotopy == "valve-width" and can_homotopy or homotopy_steps:
                nlp_sol, stats, dt_h, P_h, steps = self._valve_homotopy(dae, P, lbg, ubg, w0)
                homotopy_steps += steps
                solve_s += dt_h
                iterations += sum(h["iterations"] for h in steps)
                cpu_s += sum(h["cpu_s"] for h in steps)
                if P_h is not None:
                    P, S = P_h, self.solver_function(warm=True)
        rstat = stats.get("return_status", "?")
        i_w = dae.index("p", VALVE_WIDTH_PARAM) if VALVE_WIDTH_PARAM in dae.p_names else None
        solver = {"name": "ipopt", "linear_solver": self.linear_solver, "return_status": rstat,
                  "success": bool(stats.get("success", False)), "iterations": iterations,
                  "build_time_s": self.build_s, "solve_time_s": solve_s, "solve_cpu_s": cpu_s,
                  "warm_start": warm_start is not None, "intervals": st.intervals,
                  "initial_guess": (None if warm_start is not None else
                                    guess if isinstance(guess, str) else guess.source or "schedule"),
                  "transcription": st.transcription, "n_variables": tr.n_w, "n_constraints": tr.n_g,
                  # the independent variable (antig.ocp.phase for the pulsatile fidelity)
                  "clock": tr.clock,
                  "derivatives": tr.resolved_derivatives(st.derivatives),
                  # the coarser grids solved first (mesh sequence), coarsest first
                  "mesh_sequence": sequence if self.sequenced else [],
                  # the larger smoothness weights solved first, largest first
                  "smoothness_continuation": sequence if self.continued else [],
                  # the venous valves' opening width of the NLP (the model's unless the
                  # homotopy stopped short of it); baselines and re-simulations use the model's
                  "valve_width_mmHg": (VALVE_WIDTH_MMHG if i_w is None else float(P[tr.ix_p_model][i_w])),
                  "homotopy": [{k: v for k, v in h.items() if k != "cpu_s"} for h in homotopy_steps]}
        self._say(f"  IPOPT: {rstat} after {solver['iterations']} iterations in {solve_s:.2f} s")
        # iterations and solve time of the whole run: the mesh sequence's levels too
        solver["iterations"] += sum(e["iterations"] for e in sequence)
        solver["solve_time_s"] += sum(e["solve_time_s"] for e in sequence)

        def realise(wv, trn):
            t_k, U = trn.schedule_knots(wv)
            cmds = {b: np.maximum(U[i], 0.0) for i, grp in enumerate(trn.groups) for b in grp}
            sched = schedule_from_knots(t_k, cmds)
            r = simulate(dae, profile, suit=sched, pressure_breathing=prob.pressure_breathing,
                         t_end=self.t_end, dt=RESIM_DT_S)
            return cmds, sched, r

        status = "optimal" if rstat in IPOPT_SUCCESS else ("infeasible" if rstat in IPOPT_INFEASIBLE else "failed")
        final_tr, final_S = tr, S
        cmds, sched, resim = realise(nlp_sol["w"], tr)
        m, tm = margin(resim, st)
        self._say(f"  re-simulated: min margin {m:.2f} mmHg at {tm:.2f} s")
        # discretisation error between the collocation grid and the re-simulation: raise the
        # threshold LOCALLY, at the collocation points of the intervals where the
        # re-simulation falls short (and their neighbours), by the shortfall + 0.1 mmHg, and
        # re-solve (warm), at most 3 times. (A uniform back-off would tax the whole horizon
        # for one local dip and make the optimum depend on how the grid falls.)
        back = np.zeros(tr.t_colloc.size)
        for _ in range(3 if backoff else 0):
            if status != "optimal" or m >= -MARGIN_TOL_MMHG:
                break
            trial = back + local_backoff(tr, resim, st, active, tr.knot_times(nlp_sol["w"]))
            lbg_b, ubg_b = tr.signal_bounds(st.min_mmHg + trial, active)
            Sw = self.solver_function(warm=True)
            sol_b, stb, dt_b = self.call_solver(Sw, tr, P, lbg_b, ubg_b, nlp_sol["w"], nlp_sol["lam_g"], nlp_sol["lam_x"])
            solver["iterations"] += int(stb.get("iter_count", 0))
            solver["solve_time_s"] += dt_b
            solver["solve_cpu_s"] += stb["cpu_s"]
            if stb.get("return_status") not in IPOPT_SUCCESS:
                # the result stays the last accepted solution, and so does its status
                solver["backoff_failed"] = stb.get("return_status", "?")
                self._say(f"  local back-off re-solve: {solver['backoff_failed']}; keeping the last solution")
                break
            solver["return_status"] = stb.get("return_status", "?")
            nlp_sol, final_S, back = sol_b, Sw, trial
            cmds, sched, resim = realise(nlp_sol["w"], tr)
            m, tm = margin(resim, st)
            self._say(f"  local back-off up to {back.max():.2f} mmHg: re-simulated min margin {m:.2f} mmHg at {tm:.2f} s")
        back = float(back.max())
        solver["backoff_mmHg"] = back
        objective = nlp_sol["f"] * tr.J_ref
        violation = None
        if status != "optimal" and elastic:
            self._say("  elastic re-solve (slack on the path constraint)...")
            te = time.perf_counter()
            if self._elastic is None:
                tre = build_transcription(self.dae, prob.profile, st, self.t0, self.t_end, elastic=True)
                self._elastic = (tre, make_solver(tre, self.verbose, linear=self.linear_solver))
            tre, Se = self._elastic
            if st.causal:
                tre.ubx = causal_upper_bounds(tre, profile, opening_g(st, dae), st.ready_kPa)
            lbg_e, ubg_e = tre.signal_bounds(st.min_mmHg, active)
            w0e = tre.initial_guess(interp(g_res.x), interp(g_res.z), u_guess, P, st.min_mmHg, active)
            ubx_e = tre.ubx.copy()
            ubx_e[tre.ix_s] = np.where(active, np.inf, 0.0)
            with blas_single_thread():
                sole = Se(x0=w0e, p=P, lbx=tre.lbx, ubx=ubx_e, lbg=lbg_e, ubg=ubg_e)
            se = Se.stats()
            we = np.array(sole["x"]).ravel()
            nlp_sol = {"w": we, "lam_g": np.array(sole["lam_g"]).ravel(), "lam_x": np.array(sole["lam_x"]).ravel(),
                       "p": P.copy(), "f": float(sole["f"])}
            final_tr, final_S = tre, Se
            s = we[tre.ix_s] * tre.sig_scale
            k = int(np.argmax(s))
            solver["elastic"] = {"return_status": se.get("return_status"), "iterations": int(se.get("iter_count", -1)),
                                 "solve_time_s": time.perf_counter() - te}
            max_s = float(s[k])
            cmds, sched, resim = realise(we, tre)
            m, tm = margin(resim, st)
            t_col_e = tre.colloc_times(we)
            # converged: the smallest achievable violation; otherwise only the last
            # iterate's, which says nothing about how close the problem can get
            converged = se.get("return_status") in IPOPT_SUCCESS
            violation = {"max_violation_mmHg": max_s, "t_max_violation_s": float(t_col_e[k]),
                         "resim_min_margin_mmHg": m, "t_resim_min_margin_s": tm, "converged": bool(converged)}
            if converged:
                status = "infeasible" if max_s > MARGIN_TOL_MMHG / 5 else status
            objective = float(tre.effort_fun(we))
            self._say(f"  smallest achievable violation {max_s:.2f} mmHg at {t_col_e[k]:.2f} s" if converged else
                      f"  the elastic re-solve ended {se.get('return_status')}: the smallest achievable violation "
                      f"is not known (its last iterate: {max_s:.2f} mmHg at {t_col_e[k]:.2f} s)")
        solver["total_s"] = time.perf_counter() - t_all
        t_r = resim.t
        t_knots = final_tr.schedule_knots(nlp_sol["w"])[0]
        # the phase clock: the solution's heart beats over the horizon
        solver["beats"] = float(final_tr.beats(nlp_sol["w"]).sum()) if final_tr.clock == "phase" else None
        eff = effort_of(t_r, np.vstack([np.interp(t_r, t_knots, cmds[b]) for b in bl]))
        return OptimizationResult(
            status=status, problem=self.problem, t_knots=t_knots, commands_kPa=cmds, schedule=sched,
            resim=resim, objective=objective, effort_kPa2_s=eff, min_margin_mmHg=m, t_min_margin_s=tm,
            baselines=baselines, baseline_results=base_res, solver=solver, violation=violation,
            nlp_solution=nlp_sol, transcription=final_tr, nlp_solver=final_S,
            params={n: float(v) for n, v in zip(dae.p_names, dae.p_values)},
        )


def local_backoff(tr: Transcription, resim: SimulationResult, st: OCPSettings, active: np.ndarray,
                  t_grid: np.ndarray | None = None) -> np.ndarray:
    """Threshold increments (mmHg) per collocation point from a re-simulation's shortfall.

    For every interval whose re-simulated signal falls below the threshold (at active
    times), its collocation points and those of its two neighbours get the interval's
    largest shortfall plus 0.1 mmHg; elsewhere 0.

    Parameters
    ----------
    tr : Transcription
        The transcription solved (its grid and collocation times).
    resim : SimulationResult
        The re-simulation of its solution.
    st : OCPSettings
        The constraint (signal, threshold in mmHg, ``from_s``, ``above_g``).
    active : numpy.ndarray
        Boolean mask of the active collocation points, shape ``(N * d,)``.
    t_grid : numpy.ndarray, optional
        The solution's interval boundaries in time, s (default ``tr.t_grid``; the phase
        clock's come from the solution, :meth:`PhaseTranscription.knot_times`).

    Returns
    -------
    numpy.ndarray
        Shape ``(N * d,)``: increments in mmHg, zero at inactive points.
    """
    d = tr.t_colloc.size // tr.N
    act_t = st.constraint.active(resim.t, resim["gz"])
    short = np.zeros(tr.N)
    m = resim[st.signal] - st.min_mmHg
    t_grid = tr.t_grid if t_grid is None else t_grid
    k_of_t = np.clip(np.searchsorted(t_grid, resim.t, side="right") - 1, 0, tr.N - 1)
    bad = act_t & (m < 0)
    np.maximum.at(short, k_of_t[bad], -m[bad])
    inc = np.where(short > 0, short + 0.1, 0.0)
    inc = np.maximum(inc, np.maximum(np.r_[inc[1:], 0.0], np.r_[0.0, inc[:-1]]))
    return np.repeat(inc, d) * active


def solve(path_or_problem, intervals: int | None = None, verbose: bool = False) -> OptimizationResult:
    """Solve an optimisation problem file (or a loaded :class:`OptimizationProblem`) once.

    The one-call wrapper of :class:`ProtectionOCP` used by ``antig solve``.

    Parameters
    ----------
    path_or_problem : str, Path or OptimizationProblem
        A problem file with ``[suit] schedule = "optimize"``, a bundled problem name
        (``"ror-7g"``) or a loaded problem.
    intervals : int, optional
        Collocation intervals over the run (default: the file's ``[solver] intervals``).
    verbose : bool
        Print progress and IPOPT's log.

    Returns
    -------
    OptimizationResult
        Bladder commands in kPa at ``t_knots`` (s); effort in kPa^2 s; margins (signal
        minus threshold) in mmHg at times in s, from the re-simulation at 0.01 s; the
        baselines (no suit, standard valve) likewise. Never raises for an infeasible
        problem: status "infeasible" with the smallest achievable peak violation (mmHg)
        in ``violation``.
    """
    if not is_optimisation(path_or_problem):
        path_or_problem = load_optimization_problem(path_or_problem, intervals)
    if path_or_problem.maneuver is not None:  # G(t) is a decision: antig.ocp.maneuver
        op = path_or_problem
        if intervals is not None and op.settings.intervals != intervals:
            op = replace(op, settings=replace(op.settings, intervals=int(intervals)))
        res = solve_maneuver(op, verbose)
    else:
        res = ProtectionOCP(path_or_problem, intervals=intervals, verbose=verbose).solve()
    analyse_valve_law(res)  # here, so that writing the result never simulates
    return res


def solve_problem(path_or_problem, intervals: int | None = None, verbose: bool = False) -> OptimizationResult:
    """Deprecated name of :func:`solve` (``antig.solve``); removed in the next release.

    Parameters
    ----------
    path_or_problem : str, Path or OptimizationProblem
        As for :func:`solve`.
    intervals : int, optional
        As for :func:`solve`.
    verbose : bool
        As for :func:`solve`.

    Returns
    -------
    OptimizationResult
    """
    import warnings

    warnings.warn("solve_problem is deprecated: use antig.solve (antig.ocp.design.solve)", DeprecationWarning,
                  stacklevel=2)
    return solve(path_or_problem, intervals, verbose)
