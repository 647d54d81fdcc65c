"""Collocation of the pulsatile circulation with the cardiac phase as the clock: each beat
keeps its systole and diastole on the same collocation points, time and effort become
states, and a schedule change only stretches or shrinks the beats (the change of variable
and why: docs/optimisation.md#pulsatile-problems-the-beat-as-the-clock).
"""

from __future__ import annotations

import warnings
from dataclasses import fields

import casadi as ca
import numpy as np
import scipy.optimize as so
import scipy.sparse as sp

from ..model.dae import CirculationDAE
from ..profiles import GProfile
from ..simulate import input_expressions, simulate
from .derivatives import _to_casadi
from .causal import causal_upper_bounds
from .circulation import circulation_stage, opening_g
from .collocation import collocate
from .nlp import Transcription
from .objectives import objective as objective_kind
from .settings import OCPSettings
from .stage import DEGREE, StageModel, radau_matrices

__all__ = ["PhaseTranscription", "phase_stage", "build_phase_transcription", "events", "GUESS_DT_S"]

#: output step of the standard-valve run that places the segments and the guess, s
GUESS_DT_S = 0.005
#: fewer collocation intervals per beat than this draw a warning (the valves open and close
#: within a tenth of a beat)
MIN_INTERVALS_PER_BEAT = 12
#: why a pulsatile NLP takes no model-parameter variants
PARAMS_MESSAGE = ("model-parameter variants of a pulsatile problem are not offered: its resting state is "
                  "found on the beat-averaged model (antig.model.variants.variant_dae); change the model "
                  "file instead")
#: scale of the time state, s per unit decision
TIME_SCALE_S = 10.0
#: the effort state's scale, as a fraction of J_ref (c_max^2 (t_end - t0))
EFFORT_SCALE = 0.01


class PhaseTranscription(Transcription):
    """A :class:`~antig.ocp.nlp.Transcription` whose clock is the cardiac phase.

    As its base, but for: ``t0``, ``t_end``, ``t_grid`` and ``t_colloc`` are values of the
    segment variable sigma (``t_grid`` 0 .. number of segments; module notes); the times in
    s of the standard-valve run are ``info["t_grid_guess_s"]``, those of a SOLUTION
    :meth:`knot_times` and :meth:`colloc_times`. The stage states are the model's, then
    ``time_s`` (``info["i_time"]``), ``effort`` (``info["i_effort"]``) and the segments'
    beats ``beats_<i>`` (``info["i_beats"]``); the initial-state parameter likewise
    (:meth:`initial_state`; the beats are free: their initial-state rows have infinite
    bounds). There are no exogenous samples: the profile is part of the NLP
    (:meth:`parameter_vector` refuses another).

    Parameters
    ----------
    base : Transcription
        The collocation NLP of the phase-clock stage model (:func:`collocate`), whose
        fields this one takes over.

    Attributes
    ----------
    clock : str
        ``"phase"``.
    info : dict
        Besides the base class's: ``i_phase``, ``i_time``, ``i_effort``, ``i_beats``
        (state indices), ``nx_model``, ``t0_s``, ``t_end_s``, ``t_events_s`` (segment
        ends, s), ``beats_guess`` and ``t_grid_guess_s`` (the standard-valve run's),
        ``intervals_per_segment``, ``active`` (the path constraint's points).
    """

    clock = "phase"

    def __init__(self, base: Transcription):
        for f in fields(Transcription):
            setattr(self, f.name, getattr(base, f.name))

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """The stage's initial state from the model's.

        Parameters
        ----------
        x0 : numpy.ndarray (nx_model,)
            Initial state of the pulsatile model, model units.

        Returns
        -------
        numpy.ndarray
            x0, then t0 (s), zero effort and the guess's beats of each segment (free: their
            initial-state rows do not bind).
        """
        return np.concatenate([np.asarray(x0, dtype=float).ravel(), [self.info["t0_s"], 0.0],
                               self.info["beats_guess"]])

    def _state(self, w: np.ndarray, i: int, nodes) -> np.ndarray:
        w = np.asarray(w).ravel()
        return w[nodes[..., i]].ravel() * self.stage.x_scale[i]

    def knot_times(self, w: np.ndarray) -> np.ndarray:
        """Times of the control knots (interval boundaries) of a solution ``w``.

        Parameters
        ----------
        w : numpy.ndarray (n_w,)
            A decision vector (scaled), e.g. ``result.nlp_solution["w"]``.

        Returns
        -------
        numpy.ndarray (N+1,)
            The time state at the interval boundaries, s.
        """
        return self._state(w, self.info["i_time"], np.concatenate([self.ix_x[:, 0], self.ix_x[-1:, -1]]))

    def colloc_times(self, w: np.ndarray) -> np.ndarray:
        """Times of the collocation points (interval ends included) of a solution ``w``.

        Parameters
        ----------
        w : numpy.ndarray (n_w,)
            A decision vector (scaled), e.g. ``result.nlp_solution["w"]``.

        Returns
        -------
        numpy.ndarray (N*d,)
            The time state at the collocation points, s.
        """
        return self._state(w, self.info["i_time"], self.ix_x[:, 1:])

    def schedule_knots(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Knot times (s) and commands (kPa) of a solution ``w``, from t0 to t_end.

        A solution meets t0 and t_end to the solver's tolerance; the first and last knots
        are set to them exactly. (An iterate that stopped short, e.g. of a failed solve,
        keeps its increasing knots inside (t0, t_end), and t_end gets the interpolated
        command: its schedule can always be re-simulated.)

        Parameters
        ----------
        w : numpy.ndarray (n_w,)
            A decision vector (scaled), e.g. ``result.nlp_solution["w"]``.

        Returns
        -------
        t : numpy.ndarray (n,)
            Strictly increasing knot times from t0 to t_end, s.
        commands : numpy.ndarray (n_groups, n)
            The commands at ``t``, kPa.
        """
        t, U = self.knot_times(w), self.commands_kPa(w)
        t0, t_end = self.info["t0_s"], self.info["t_end_s"]
        keep = np.zeros(t.size, dtype=bool)
        last = t0
        for k in range(1, t.size):
            if last + 1e-9 < t[k] < t_end - 1e-9:
                keep[k], last = True, t[k]
        keep[0] = True
        t_in = np.concatenate([[t0], t[1:][keep[1:]]])
        U_in = U[:, keep]
        order_t = np.maximum.accumulate(t)  # for the interpolation at t_end
        U_end = np.array([np.interp(t_end, order_t, u) for u in U])[:, None]
        return np.append(t_in, t_end), np.hstack([U_in, U_end])

    def effort_kPa2_s(self, w: np.ndarray) -> float:
        """The effort state at the end of a solution ``w``.

        Parameters
        ----------
        w : numpy.ndarray (n_w,)
            A decision vector (scaled), e.g. ``result.nlp_solution["w"]``.

        Returns
        -------
        float
            The NLP's effort integral, kPa^2 s (kPa s for "effort-l1").
        """
        return float(self._state(w, self.info["i_effort"], self.ix_x[-1:, -1])[0])

    def beats(self, w: np.ndarray) -> np.ndarray:
        """The beats of every segment of a solution ``w``.

        Parameters
        ----------
        w : numpy.ndarray (n_w,)
            A decision vector (scaled), e.g. ``result.nlp_solution["w"]``.

        Returns
        -------
        numpy.ndarray (n_segments,)
            Beats (cycles of the cardiac phase) of each segment.
        """
        return np.array([self._state(w, i, self.ix_x[:1, 0])[0] for i in self.info["i_beats"]])

    def parameter_vector(self, params=None, profile=None, pressure_breathing=None) -> np.ndarray:
        """As the base method, but the G profile is built in: another one raises.

        Parameters
        ----------
        params : dict of str to float, optional
            Must be empty: model-parameter variants of a pulsatile problem are not offered
            (``PARAMS_MESSAGE``).
        profile : GProfile, optional
            Must be the profile of the build (or None).
        pressure_breathing : bool, optional
            Must be the settings' (or None).

        Returns
        -------
        numpy.ndarray (n_P,)
            The parameter vector.

        Raises
        ------
        ValueError
            For ``params``, a ``profile`` other than the one of the build, or a
            ``pressure_breathing`` other than the settings'.
        """
        if profile is not None and profile is not self.profile:
            raise ValueError("a pulsatile (phase-clock) NLP is built for its G profile: "
                             "build a new ProtectionOCP for another profile")
        if pressure_breathing is not None and bool(pressure_breathing) != bool(self.settings.pressure_breathing):
            raise ValueError("a pulsatile (phase-clock) NLP is built with its pressure-breathing setting")
        if params:
            raise ValueError(PARAMS_MESSAGE)
        return self.p_default.copy()

    def active_mask(self, gz_colloc=None) -> np.ndarray:
        """Where the path constraint holds, at the collocation points.

        Parameters
        ----------
        gz_colloc : numpy.ndarray, optional
            Ignored (the window is cut into segments at the build).

        Returns
        -------
        numpy.ndarray (N*d,) of bool
            The points of the segments inside the window (module notes), and the last point
            of the segment before each (its time is the window's start).
        """
        return self.info["active"].copy()

    def initial_guess(self, x_of_t, z_of_t, u_of_t, P=None, threshold=None, active=None) -> np.ndarray:
        """Decision vector from trajectories in TIME.

        The callables take an ARRAY of times (s) and return one column per time: ``x_of_t``
        (nx_model, n) model states, ``z_of_t`` (nz, n), ``u_of_t`` (n_c, n) commands in kPa
        (:meth:`antig.ocp.design.ProtectionOCP.solve` passes interpolants of a simulation
        over [t0, t_end]). Each segment's nodes are placed at equal steps of the guess's
        phase between its event times; the effort state is the running effort of
        ``u_of_t``; the beats states are the guess's beats per segment; the rest as
        :meth:`Transcription.initial_guess` (clipped to the bounds; the elastic slacks the
        guess's violation).

        Parameters
        ----------
        x_of_t, z_of_t, u_of_t : callable
            Arrays of times (s) -> (nx_model, n), (nz, n), (n_c, n) (kPa).
        P : numpy.ndarray (n_P,), optional
            Parameters for the elastic slacks' guess (default ``p_default``).
        threshold : float, optional
            Threshold of the slack guess, mmHg (default ``settings.min_mmHg``).
        active : numpy.ndarray (N*d,) of bool, optional
            Where the constraint holds for the slack guess (default :meth:`active_mask`).

        Returns
        -------
        numpy.ndarray (n_w,)
            The scaled decision vector, clipped to [lbx, ubx].
        """
        info = self.info
        i_ph, nxm = info["i_phase"], info["nx_model"]
        t_s = np.arange(info["t0_s"], info["t_end_s"] + GUESS_DT_S / 2, GUESS_DT_S)
        t_s[-1] = min(t_s[-1], info["t_end_s"])
        phase = np.asarray(x_of_t(t_s), dtype=float)[i_ph]
        nc = self.ix_u.shape[0]
        cw = np.full(nc, 1.0 / nc) if self.stage.c_weights is None else np.asarray(self.stage.c_weights, dtype=float)
        C = np.atleast_2d(np.asarray(u_of_t(t_s), dtype=float))
        integrand = cw @ objective_kind(self.objective).integrand(C)
        E = np.concatenate([[0.0], np.cumsum((integrand[1:] + integrand[:-1]) / 2 * np.diff(t_s))])
        ph_ev = np.interp(info["t_events_s"], t_s, phase)  # phase at the segment ends
        beats = np.diff(ph_ev)
        tau = radau_matrices()[0]
        sig = self.t_grid[:-1, None] + tau[None, :] * np.diff(self.t_grid)[:, None]  # (N, d+1)

        def time_of(sv):
            seg = np.clip(np.ceil(sv - 1e-9) - 1, 0, beats.size - 1).astype(int)
            return np.interp(ph_ev[seg] + (sv - seg) * beats[seg], phase, t_s)

        t_node = time_of(sig.ravel())
        X = np.vstack([np.asarray(x_of_t(t_node), dtype=float)[:nxm], t_node, np.interp(t_node, t_s, E),
                       np.repeat(beats[:, None], t_node.size, axis=1)])
        w = np.zeros(self.n_w)
        w[self.ix_x] = X.T.reshape(self.N, -1, X.shape[0]) / self.stage.x_scale
        if self.ix_z.shape[2]:
            Z = np.asarray(z_of_t(t_node), dtype=float).T.reshape(self.N, -1, self.ix_z.shape[2])
            w[self.ix_z] = Z[:, 1:] / self.stage.z_scale
        w[self.ix_u] = np.atleast_2d(np.asarray(u_of_t(time_of(self.t_grid)), dtype=float)) / self.c_scale[:, None]
        w = np.clip(w, self.lbx, self.ubx)
        self._guess_slacks(w, P, threshold, active)
        return np.clip(w, self.lbx, self.ubx)


def events(profile: GProfile, settings: OCPSettings, t0: float, t_end: float) -> np.ndarray:
    """The segment ends of the phase clock.

    Parameters
    ----------
    profile : GProfile
        G(t).
    settings : OCPSettings
        ``from_s`` (s) and ``above_g`` (G) of the path constraint.
    t0, t_end : float
        Horizon, s.

    Returns
    -------
    numpy.ndarray
        t0, ``from_s`` and the times where the profile crosses ``above_g`` inside
        (t0, t_end), then t_end; increasing, s (events closer than 50 ms merged).
    """
    ev = [t0, t_end]
    if settings.from_s is not None and t0 < settings.from_s < t_end:
        ev.append(float(settings.from_s))
    if settings.above_g is not None:
        t = np.linspace(t0, t_end, int((t_end - t0) / 0.01) + 2)
        d = np.asarray(profile(t)) - settings.above_g
        for k in np.flatnonzero(np.sign(d[1:]) != np.sign(d[:-1])):
            ev.append(float(so.brentq(lambda s: float(profile(s)) - settings.above_g, t[k], t[k + 1])))
    ev = np.unique(np.round(ev, 9))
    keep = np.concatenate([[True], np.diff(ev) > 0.05])  # events closer than 50 ms merge
    return ev[keep] if ev[keep][-1] == t_end else np.append(ev[keep][:-1], t_end)


def phase_stage(dae: CirculationDAE, profile: GProfile, settings: OCPSettings, groups: list[list[str]],
                J_ref: float, beats_scale: np.ndarray) -> StageModel:
    """The pulsatile circulation as a stage model on the segmented phase clock.

    Parameters
    ----------
    dae : CirculationDAE
        Pulsatile (a ``phase`` state, beats).
    profile : GProfile
        G(t), evaluated at the time state.
    settings : OCPSettings
        The signal, pressure breathing and objective kind.
    groups : list of list of str
        The bladders of each command.
    J_ref : float
        The objective normalisation (kPa^2 s), for the effort state's scale.
    beats_scale : numpy.ndarray
        One scale per segment (the guess's beats): the number of segments.

    Returns
    -------
    StageModel
        States: the model's, ``time_s``, ``effort`` and ``beats_<i>``; no exogenous
        inputs; the stage's ``t`` input is sigma (segment i: sigma in (i, i + 1]).
    """
    base = circulation_stage(dae, settings, groups)
    nx, nz, nc, _, npar = base.dims
    n_seg = len(beats_scale)
    i_ph = dae.index("x", "phase")
    xs = ca.SX.sym("x", nx + 2 + n_seg)
    z, c, p = ca.SX.sym("z", nz), ca.SX.sym("c", nc), ca.SX.sym("p", npar)
    sigma = ca.SX.sym("sigma")
    x, t, B = xs[:nx], xs[nx], xs[nx + 2:]
    # the beats of the segment of this point: sigma is a constant of the point (a
    # collocation time), so the choice is exact; a segment owns its end sigma = i + 1
    b_here = B[0]
    for i in range(1, n_seg):
        b_here = ca.if_else(sigma > i + 1e-9, B[i], b_here)
    u = input_expressions(dae, profile, "none", settings.pressure_breathing, t=t)
    e = ca.vertcat(u[dae.index("u", "gz")], u[dae.index("u", "pbg")])
    ode, alg, sig = base.f(t, x, z, c, e, p)
    dt_ds = b_here / ode[i_ph]
    cw = np.asarray(base.c_weights, dtype=float)
    integrand = ca.dot(ca.DM(cw), objective_kind(settings.objective).integrand(c))
    ode_s = [ode[i] * dt_ds if i != i_ph else b_here for i in range(nx)]
    f = ca.Function("phase_stage", [sigma, xs, z, c, ca.SX.sym("e", 0), p],
                    [ca.vertcat(*ode_s, dt_ds, integrand * dt_ds, ca.SX.zeros(n_seg)), alg, sig])
    x_scale = np.concatenate([base.x_scale, [TIME_SCALE_S, EFFORT_SCALE * J_ref], beats_scale])
    return StageModel(f=f, x_scale=x_scale, z_scale=base.z_scale,
                      # beats at least a tenth of the guess's: the clock never stops
                      x_lb=np.concatenate([base.x_lb, [-np.inf, -np.inf], 0.1 * np.asarray(beats_scale)]),
                      alg_scale=base.alg_scale, z_guess=base.z_guess, c_weights=base.c_weights,
                      c_scale=base.c_scale,
                      x_names=[*base.x_names, "time_s", "effort", *[f"beats_{i}" for i in range(n_seg)]],
                      e_names=[], p_names=base.p_names)


def build_phase_transcription(dae: CirculationDAE, profile: GProfile, settings: OCPSettings, t0: float,
                              t_end: float, elastic: bool = False, elastic_effort_weight: float = 1e-4,
                              parallelization: str = "serial") -> PhaseTranscription:
    """The collocation NLP of a pulsatile suit-schedule problem on the phase clock.

    Runs the standard G-valve once (nominal parameters, ``GUESS_DT_S`` output) to share the
    intervals among the segments and to scale the beats; see the module notes.

    Parameters
    ----------
    dae : CirculationDAE
        Pulsatile.
    profile : GProfile
        G(t).
    settings : OCPSettings
        As for :func:`antig.ocp.design.build_transcription`; ``objective`` "effort"
        or "effort-l1" (the "peak" objective is not offered on this clock), collocation.
    t0, t_end : float
        Horizon, s.
    elastic, elastic_effort_weight, parallelization
        As for :func:`antig.ocp.design.build_transcription`.

    Returns
    -------
    PhaseTranscription

    Raises
    ------
    ValueError
        For the "peak" objective, multiple shooting, a DAE without a phase state, or
        fewer intervals than twice the segments.
    """
    if "phase" not in dae.x_names:
        raise ValueError("the phase-clock transcription needs the pulsatile fidelity")
    if not objective_kind(settings.objective).phase_clock:
        raise ValueError(f"objective {settings.objective!r} is not available on the pulsatile fidelity "
                         "(use 'effort' or 'effort-l1')")
    if settings.transcription != "collocation":
        raise ValueError("the pulsatile fidelity is transcribed by collocation only")
    bladders = list(dae.spec.suit.bladders)
    if not bladders:
        raise ValueError(f"model {dae.spec.name} has no suit bladders to optimise")
    groups = [bladders] if settings.bladders == "shared" else [[b] for b in bladders]
    nc = len(groups)
    c_max = float(settings.max_kPa)
    J_ref = objective_kind(settings.objective).reference(c_max, t_end - t0)
    nxm = len(dae.x_names)
    i_ph, i_t, i_e = dae.index("x", "phase"), nxm, nxm + 1
    ev = events(profile, settings, t0, t_end)
    n_seg = ev.size - 1
    run = simulate(dae, profile, suit="standard", pressure_breathing=settings.pressure_breathing, t_end=t_end,
                   dt=GUESS_DT_S)
    phase = run.x[:, i_ph]
    beats = np.diff(np.interp(ev, run.t, phase))
    N = int(settings.intervals)
    if N < MIN_INTERVALS_PER_BEAT * beats.sum():
        warnings.warn(f"{N} intervals over the {beats.sum():.1f} beats of the standard G-valve run are fewer than "
                      f"{MIN_INTERVALS_PER_BEAT} per beat: IPOPT may not converge (a 5-s problem at 7.5 per beat "
                      "took 552 iterations and failed; at 12 per beat it solved in 41)", RuntimeWarning, stacklevel=2)
    if N < 2 * n_seg:
        raise ValueError(f"{N} intervals are too few for the {n_seg} segments of the phase clock (>= {2 * n_seg})")
    # intervals per segment in proportion to its beats (largest remainders, at least 2)
    share = N * beats / beats.sum()
    n_k = np.maximum(2, np.floor(share).astype(int))
    while n_k.sum() < N:
        n_k[np.argmax(share - n_k)] += 1
    while n_k.sum() > N:
        n_k[np.argmax(np.where(n_k > 2, n_k - share, -np.inf))] -= 1
    sigma_grid = np.concatenate([[0.0]] + [i + np.arange(1, n + 1) / n for i, n in enumerate(n_k)])
    stage = phase_stage(dae, profile, settings, groups, J_ref, beats)
    i_b = nxm + 2 + np.arange(n_seg)
    x0 = np.concatenate([run.x[0], [t0, 0.0], beats])
    tr = collocate(stage, 0.0, float(n_seg), N, p_default=dae.p_values, x0_default=x0,
                   e_default=np.zeros((0, N * DEGREE)), c_max=c_max, rate_max_per_s=np.inf,
                   objective=settings.objective, smoothness=0.0, elastic=elastic, threshold=settings.min_mmHg,
                   active=None, elastic_effort_weight=elastic_effort_weight, t_grid=sigma_grid,
                   parallelization=parallelization, effort_weight=0.0)
    tr = PhaseTranscription(tr)
    tr.ix_p_e = None  # no exogenous samples: G is a function of the time state
    tr.dae, tr.profile, tr.settings, tr.groups = dae, profile, settings, groups
    tr.J_ref = J_ref
    # the beats are free: their initial-state rows do not bind
    tr.lbg[tr.ig_x0[i_b]] = -np.inf
    tr.ubg[tr.ig_x0[i_b]] = np.inf
    # where the constraint holds: segments inside [from_s, t_end] (and above_g), plus the
    # end point of the segment before (at the window's start)
    seg_mid = (ev[:-1] + ev[1:]) / 2
    on = settings.constraint.active(seg_mid, np.asarray(profile(seg_mid)), tol_s=0.0)
    seg_of_point = np.repeat(np.repeat(np.arange(n_seg), n_k), DEGREE)
    active = on[seg_of_point]
    ends = np.cumsum(n_k) * DEGREE - 1  # the last point of every segment
    active[ends[:-1]] |= on[1:]
    t_grid_guess = np.interp(np.interp(sigma_grid, np.arange(n_seg + 1), np.interp(ev, run.t, phase)), phase, run.t)
    tr.info.update({"J_ref": J_ref, "i_phase": i_ph, "i_time": i_t, "i_effort": i_e, "i_beats": i_b,
                    "nx_model": nxm, "t0_s": float(t0), "t_end_s": float(t_end), "t_events_s": ev,
                    "beats_guess": beats, "intervals_per_segment": n_k, "active": active,
                    "t_grid_guess_s": t_grid_guess})
    tr.lbg, tr.ubg = tr.signal_bounds(settings.min_mmHg, active)
    if elastic:
        tr.ubx[tr.ix_s[~active]] = 0.0
    us = tr.c_scale
    ts = stage.x_scale[i_t]
    t_node = np.concatenate([tr.ix_x[:, 0, i_t], tr.ix_x[-1:, -1, i_t]])
    # the segment ends at their event times (the last at t_end)
    A_ev = sp.csc_matrix((np.ones(n_seg), (np.arange(n_seg), t_node[np.cumsum(n_k)])), shape=(n_seg, tr.n_w))
    # rate limit in time: -r (t_{k+1} - t_k) <= c_{k+1} - c_k <= r (t_{k+1} - t_k), rows
    # scaled by r dt_k of the guess (O(1))
    r = float(settings.rate_limit_kPa_per_s)
    dt_guess = np.diff(t_grid_guess)
    ci, kk = np.repeat(np.arange(nc), N), np.tile(np.arange(N), nc)
    rows = np.arange(nc * N)
    sc = 1.0 / (r * dt_guess[kk])
    A_du = sp.csc_matrix((np.concatenate([us[ci] * sc, -us[ci] * sc]),
                          (np.concatenate([rows, rows]), np.concatenate([tr.ix_u[ci, kk + 1], tr.ix_u[ci, kk]]))),
                         shape=(nc * N, tr.n_w))
    A_dt = sp.csc_matrix((np.concatenate([ts / dt_guess[kk], -ts / dt_guess[kk]]),
                          (np.concatenate([rows, rows]), np.concatenate([t_node[kk + 1], t_node[kk]]))),
                         shape=(nc * N, tr.n_w))
    # objective: the final effort state, plus smoothness * sum (dc)^2 / dt_k (of the guess) / nc
    # (the elastic problem keeps collocate's own tiny effort term and adds the smoothness)
    lin = np.zeros(tr.n_w)
    if not elastic:
        lin[tr.ix_x[-1, -1, i_e]] = stage.x_scale[i_e] / J_ref
    quad = None
    if settings.smoothness > 0:
        c_sm = 2 * settings.smoothness * us[ci] ** 2 / dt_guess[kk] / nc / J_ref
        if elastic:
            c_sm = c_sm * elastic_effort_weight
        ia, ib = tr.ix_u[ci, kk], tr.ix_u[ci, kk + 1]
        quad = sp.csc_matrix((np.concatenate([c_sm, c_sm, -c_sm, -c_sm]),
                              (np.concatenate([ia, ib, ia, ib]), np.concatenate([ia, ib, ib, ia]))),
                             shape=(tr.n_w, tr.n_w))
    tr.add_terms(rows={"events": (A_ev, ev[1:] / ts, ev[1:] / ts),
                       "rate_up": (A_du - A_dt, -np.inf, 0.0), "rate_down": (A_du + A_dt, 0.0, np.inf)},
                 quadratic=quad, linear=lin)
    tr.ig_rate = np.concatenate([tr.ig_extra["rate_up"], tr.ig_extra["rate_down"]])
    # the effort in time (kPa^2 s) is the final effort state, and the smoothness term the
    # quadratic form above (collocate's quadrature of c^2 runs in sigma)
    w_sym = tr.nlp["x"]
    i_end = int(tr.ix_x[-1, -1, i_e])
    tr.effort_fun = ca.Function("effort", [w_sym], [w_sym[i_end] * stage.x_scale[i_e]])
    q = sp.csc_matrix((tr.n_w, tr.n_w)) if quad is None else quad
    tr.info["smooth_fun"] = ca.Function("smooth", [w_sym], [0.5 * ca.bilin(_to_casadi(q * J_ref), w_sym, w_sym)])
    if settings.causal:
        # on the knot times of the standard-valve run (a solution's beats stretch a little)
        tr.ubx = causal_upper_bounds(tr, profile, opening_g(settings, dae), settings.ready_kPa)
    return tr
