"""Direct collocation of a semi-explicit DAE, parametric in the model, the initial state and
the exogenous inputs; its use for suit-schedule design and (through
:mod:`antig.ocp.maneuver`) maneuver limits. The package's one collocation implementation.

Two layers:

* :func:`collocate` transcribes a GENERIC stage model (:class:`StageModel`: ``dx/dt =
  f(t, x, z, c, e, p)``, ``0 = g(...)``, a path signal ``y(...)``, with piecewise-linear
  controls ``c``, exogenous inputs ``e`` sampled at the collocation times, static
  parameters ``p``) into an NLP. The analytic toy problem of the tests uses it directly.
* :func:`build_transcription` wraps the beat-averaged circulation DAE into a stage model
  (controls = suit commands in kPa per bladder group; exogenous = G and the
  pressure-breathing mask pressure; parameters = ``dae.p``) and calls :func:`collocate`.
  The maneuver-limit problems call :func:`collocate` on ``circulation_stage(...,
  g_control=True)`` (G the last control, no exogenous inputs) and add their objective and
  rows with :meth:`Transcription.add_terms`.

Transcription:

* horizon [t0, t_end] cut into N intervals (uniform, or from :func:`mesh`: the circulation
  problems put interval boundaries on the G profile's knots and on the constraint's start
  ``from_s``); Radau IIA collocation of
  degree 3 on every interval: x at the interval start and at the 3 collocation points,
  z at the collocation points only; ODE and algebraic equations at the collocation
  points; the end of an interval (its last Radau point, tau = 1) IS the start of the
  next (shared variables, no continuity rows). The interval ends are therefore
  collocation points: the path constraint holds at every interval boundary after t0 as well;
* the initial state x(t0) is an NLP PARAMETER (the 1-G resting state depends on the wall
  constants: :meth:`Transcription.parameter_vector` recomputes it with
  :func:`antig.model.steady.rest_state`), imposed by an equality constraint;
* controls one value per interval boundary, piecewise linear (N + 1 per control);
  bounds 0 <= c <= c_max (kPa) and |c_{k+1} - c_k| <= rate * h (or per-control bounds
  and lower/upper rate bounds: ``c_bounds``, ``c_rate_bounds``), both in the bounds
  vectors (lbx/ubx, lbg/ubg), so they change without a rebuild;
* path constraint ``y >= threshold`` at every collocation point: g holds y / 10 mmHg at
  ALL N*d points and the threshold sits in ``lbg`` (``-inf`` where inactive), so the
  threshold, a back-off and the active set (from_s, above_g) change without a rebuild;
  an elastic variant adds slacks s >= 0 (mmHg) and a peak slack S >= s;
* objective "effort": (weighted mean over control groups of) integral c^2 dt (kPa^2 s;
  the Radau quadrature is exact for the piecewise-quadratic integrand) plus
  smoothness * sum_k (c_{k+1} - c_k)^2 / h / n_c (= smoothness * mean integral (dc/dt)^2);
  "effort-l1": integral c dt (kPa s, c >= 0); "peak": the peak command plus 1e-3 of the
  effort.

Scaling: states by ``x_scale``, algebraic variables by ``z_scale``, controls by
``U_SCALE_KPA`` (or the stage model's ``c_scale``), the path signal by
``CONSTRAINT_SCALE_MMHG``, the objective by c_max^2 (t_end - t0) (c_max (t_end - t0) for
"effort-l1"), so IPOPT sees O(1) numbers.
Per-interval SX functions mapped over the N intervals inside an MX NLP (exact Hessian).

Contract of the parametric NLP (used by post-optimal sensitivities)
-------------------------------------------------------------------
``tr.nlp`` is ``{"x": w, "p": P, "f": f, "g": g}`` (MX symbols) with bounds ``tr.lbx,
tr.ubx, tr.lbg, tr.ubg``. ``P`` stacks, in this order:

1. the model parameters ``dae.p`` (every wall A, B, B_systole, ``reflex.p_set``, the
   names made free by ``build_dae(..., free=...)``): ``tr.ix_p_model``, names in
   ``tr.p_names[tr.ix_p_model]`` (e.g. ``"walls.arteries.A"``);
2. the initial state: ``tr.ix_p_x0``, names ``"x0.<state>"`` (model units, unscaled);
3. the exogenous samples at the N*d collocation times ``tr.t_colloc`` (interval ends
   included): ``tr.ix_p_e`` of shape (n_e, N*d), names ``"gz[k]"``, ``"pbg[k]"`` -- absent
   (``ix_p_e`` is None) when the exogenous inputs are decisions (``g_as_decision=True``:
   then ``tr.ix_e`` indexes them in w, ``tr.E`` is the (n_e, N*d) MX symbol, G bounded
   by ``g_bounds``, pressure breathing follows its G law).

Decision index maps into w: ``ix_x`` (N, d+1, nx) scaled states, ``ix_z`` (N, d, nz),
``ix_u`` (n_groups, N+1) scaled commands (kPa / U_SCALE_KPA), ``ix_s``/``ix_S`` (elastic),
``ix_P`` (peak), ``ix_e``, ``ix_extra``. Constraint index maps into g: ``ig_dyn``,
``ig_cont``, ``ig_x0``, ``ig_sig`` (N*d, the path signal / 10 mmHg at every collocation
point), ``ig_rate``, ``ig_elastic``, ``ig_peak``, ``ig_extra`` (rows of
:meth:`Transcription.add_terms`). dJ/dp of the optimum at fixed x0 is the
parameter gradient of the Lagrangian; the total derivative w.r.t. a wall constant adds
the path through ``x0`` (and ``reflex.p_set``), see :meth:`Transcription.parameter_vector`.
"""

from __future__ import annotations

import subprocess
import time
import warnings
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .. import units
from ..model import suit as suit_laws
from ..model.dae import CirculationDAE
from ..model.steady import SteadyStateError, rest_state
from ..profiles import GProfile
from ..simulate import input_expressions
from .derivatives import (StructuredDerivatives, _to_casadi, c_compiler, compile_in_background, compiled,
                          is_compiled, point_functions)

__all__ = ["OCPSettings", "StageModel", "Transcription", "build_transcription", "collocate",
           "circulation_stage", "effort_of", "make_solver", "U_SCALE_KPA", "CONSTRAINT_SCALE_MMHG",
           "DEGREE", "radau_matrices", "linear_solver", "variant_dae", "mesh"]

DEGREE = 3
#: IPOPT's acceptable tolerance for multiple shooting (see make_solver)
SHOOTING_ACCEPTABLE_TOL = 1e-4
#: how IPOPT gets the NLP derivatives (Transcription.derivative_options)
DERIVATIVE_MODES = ("auto", "structured", "compiled", "automatic")
#: "auto" derivatives compile from this many intervals on (or load an already compiled
#: library at any size). ror-7g at 300 intervals: compiling takes ~12 s and saves ~1.6 ms
#: per interval and IPOPT iteration (35.7 s -> 7.2 s of function evaluations over 58
#: iterations), so with ~50 iterations it pays from ~150 intervals on a first run
COMPILE_FROM_INTERVALS = 200
#: command scaling (kPa per unit decision)
U_SCALE_KPA = 10.0
#: path-constraint scaling (mmHg per unit)
CONSTRAINT_SCALE_MMHG = 10.0


@dataclass
class OCPSettings:
    """What to optimise (units in the names; pressures of the command in kPa).

    Attributes
    ----------
    signal : str
        The path-constraint signal, a key of ``dae.outputs`` (``"p_eye"``, ``"p_eye_sys"``,
        ``"p_arch"``, ``"p_brain"``), mmHg.
    min_mmHg : float
        Threshold of the path constraint ``signal >= min_mmHg``, mmHg.
    from_s : float or None
        The path constraint holds from this time on, s (a breakpoint of :func:`mesh`);
        None: from t0.
    above_g : float or None
        The path constraint holds only where the profile's G exceeds this value, G; None:
        at any G.
    objective : {"effort", "effort-l1", "peak"}
        Integral of the (bladder-weighted) squared command, kPa^2 s; integral of the
        command, kPa s; or the peak command, kPa (plus 1e-3 of the effort). See the module
        notes.
    smoothness : float
        Weight of the mean integral of (dc/dt)^2 (kPa^2/s) added to the effort (s^2 for
        the "effort" objective).
    bladders : {"shared", "separate"}
        One command for all suit bladders, or one per bladder.
    max_kPa : float
        Command bound 0 <= c <= max_kPa, kPa.
    rate_limit_kPa_per_s : float
        Bound on the command's rate |dc/dt| between interval boundaries, kPa/s.
    delay_s : float or None
        Hardware delay of the suit, s (None: the model's). Not read by the transcription:
        a delay reaches it through the model (``[suit] delay_s`` replaces the suit's delay
        in :func:`antig.problem.load_problem`).
    pressure_breathing : bool
        Pressure breathing for G follows its schedule (the ``pbg`` exogenous samples, or
        its G law when G is a decision); False: no mask pressure.
    transcription : {"collocation", "multiple-shooting"}
        Radau collocation, or multiple shooting (``shooting`` of :func:`collocate`).
    derivatives : {"auto", "structured", "compiled", "automatic"}
        How IPOPT gets the NLP derivatives (:meth:`Transcription.derivative_options`): the
        default of :func:`make_solver`. "auto" is "compiled" when that pays (a C compiler and
        ``COMPILE_FROM_INTERVALS`` intervals or more, or the library already cached),
        else "structured".
    intervals : int
        Number of intervals N.
    tol : float
        IPOPT's convergence tolerance (``ipopt.tol``).
    max_iter : int
        IPOPT's iteration limit (``ipopt.max_iter``).
    homotopy : {"auto", "valve-width", "none"}
        The venous-valve width homotopy of :meth:`antig.ocp.solve.ProtectionOCP.solve`:
        when a cold solve fails ("auto"), always ("valve-width") or never ("none").
    mesh_sequence : bool
        A cold solve on ``2 * antig.ocp.solve.MESH_SEQUENCE_MIN_INTERVALS`` intervals or more first solves
        the same problem on half the intervals (recursively) and starts from the
        simulation of that optimum's schedule (:meth:`antig.ocp.solve.ProtectionOCP.solve`);
        not when ``initial_guess`` is a schedule, which seeds the grid itself.
    initial_guess : "standard" or "none" or SuitSchedule
        The suit schedule whose simulation (states, algebraic variables and commands) is
        the initial guess of a cold solve: the standard G-valve, no suit, or a given
        schedule (``[solver] initial_guess = "FILE.csv"``, e.g. another grid's
        ``schedule.csv``).
    smoothness_continuation : tuple of float
        Larger smoothness weights (s^2 for "effort"), strictly decreasing: a cold solve
        first solves the problem with each of them in turn, each started from the
        re-simulated optimum of the one before, and starts the problem's own weight from
        the last (:meth:`antig.ocp.solve.ProtectionOCP.solve`). Empty: solve directly.
    """

    signal: str = "p_eye"
    min_mmHg: float = 21.0
    from_s: float | None = None
    above_g: float | None = None
    objective: str = "effort"  # "effort" | "effort-l1" | "peak"
    smoothness: float = 1e-3
    bladders: str = "shared"  # or "separate"
    max_kPa: float = 69.0
    rate_limit_kPa_per_s: float = 50.0
    delay_s: float | None = None  # hardware delay of the suit (None: the model's)
    pressure_breathing: bool = False
    transcription: str = "collocation"
    derivatives: str = "auto"  # "auto" | "structured" | "compiled" | "automatic"
    intervals: int = 150
    tol: float = 1e-6
    max_iter: int = 1000
    homotopy: str = "auto"  # "auto" | "valve-width" | "none"
    initial_guess: object = "standard"  # "standard" | "none" | SuitSchedule
    mesh_sequence: bool = False
    smoothness_continuation: tuple[float, ...] = ()


@dataclass
class StageModel:
    """A semi-explicit DAE for :func:`collocate`.

    ``f(t, x, z, c, e, p) -> (ode, alg, y)``: states x (nx), algebraic variables z (nz),
    controls c (nc, piecewise linear between interval boundaries), exogenous inputs e
    (ne, sampled at the collocation times), parameters p (np); y is the path signal.

    Attributes
    ----------
    f : casadi.Function
        ``(t, x, z, c, e, p) -> (ode (nx,), alg (nz,), y (scalar))`` on unscaled values
        (:func:`circulation_stage`: model units, c in kPa, e = G and pbg mmHg, y mmHg).
    x_scale : numpy.ndarray (nx,)
        State scaling: the NLP decisions are x / x_scale.
    z_scale : numpy.ndarray (nz,)
        Algebraic-variable scaling: the decisions are z / z_scale (empty when nz = 0).
    x_lb : numpy.ndarray (nx,)
        Lower bounds of the unscaled states at every state node, -inf where none.
    alg_scale : float
        The algebraic residuals enter g divided by it.
    z_guess : numpy.ndarray (nz,) or None
        Unscaled guess of the algebraic variables for multiple shooting's Newton solve of
        each step (default: z = z_scale).
    c_weights : numpy.ndarray (nc,) or None
        Weight of each control in the effort (default 1/nc each).
    c_scale : numpy.ndarray (nc,) or None
        Control scaling: the decisions are c / c_scale (default ``U_SCALE_KPA`` for every
        control, the suit commands in kPa).
    x_names, e_names, p_names : list of str
        Names of the states, exogenous inputs and parameters; the NLP parameter names
        are built from them (``p_names``, ``"x0.<state>"``, ``"<e>[k]"``).
    """

    f: ca.Function
    x_scale: np.ndarray
    z_scale: np.ndarray
    x_lb: np.ndarray  # lower bounds of the (unscaled) states, -inf where none
    alg_scale: float = 10.0
    z_guess: np.ndarray | None = None  # algebraic variables' guess for shooting (default z_scale)
    c_weights: np.ndarray | None = None  # weight of each control in the effort (default 1/nc)
    c_scale: np.ndarray | None = None  # control scaling (default U_SCALE_KPA each)
    x_names: list[str] = field(default_factory=list)
    e_names: list[str] = field(default_factory=list)
    p_names: list[str] = field(default_factory=list)

    @property
    def dims(self) -> tuple[int, int, int, int, int]:
        """(nx, nz, nc, ne, np) from the function's inputs."""
        return tuple(int(self.f.size1_in(i)) for i in (1, 2, 3, 4, 5))


def radau_matrices(d: int = DEGREE):
    """tau (d+1: 0 and the Radau points), C (derivative), D (end value), B (quadrature).

    Of the Lagrange basis polynomials l_r on the nodes tau (on [0, 1]).

    Parameters
    ----------
    d : int
        Number of Radau IIA collocation points (degree).

    Returns
    -------
    tau : numpy.ndarray (d+1,)
        0 and the Radau points; the last is 1.
    C : numpy.ndarray (d+1, d+1)
        ``C[r, j]`` = dl_r/dtau at tau_j: the derivative of the state polynomial at tau_j
        is sum_r C[r, j] X_r per unit tau (divide by the interval length for d/dt).
    D : numpy.ndarray (d+1,)
        ``D[r]`` = l_r(1): the end value of the polynomial is sum_r D[r] X_r.
    B : numpy.ndarray (d+1,)
        ``B[r]`` = integral of l_r over [0, 1]: quadrature weights (B[0] = 0 up to
        rounding).
    """
    tau = np.concatenate([[0.0], ca.collocation_points(d, "radau")])
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    B = np.zeros(d + 1)
    for r in range(d + 1):
        coeff = np.poly1d([1.0])
        for s in range(d + 1):
            if s != r:
                coeff *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
        D[r] = coeff(1.0)
        dcoeff = np.polyder(coeff)
        for j in range(d + 1):
            C[r, j] = dcoeff(tau[j])
        B[r] = np.polyint(coeff)(1.0)
    return tau, C, D, B


@dataclass
class Transcription:
    """The parametric NLP of one problem structure and how to read its solution.

    See the module notes for the contract (``nlp``, bounds, ``p_names``, index maps).
    d = :data:`DEGREE` = 3 collocation points per interval; nc controls (n_groups suit
    commands for the circulation problems), ne exogenous inputs, npar model parameters.

    Attributes
    ----------
    stage : StageModel
        The transcribed model.
    t0, t_end : float
        Horizon (s for the circulation problems).
    N : int
        Number of intervals.
    h : float
        The longest interval length (the largest step of ``t_grid``).
    t_grid : numpy.ndarray (N+1,)
        Interval boundaries from t0 to t_end: the control times.
    t_colloc : numpy.ndarray (N*d,)
        Collocation times t_grid[k] + tau_j (t_grid[k+1] - t_grid[k]), j = 1..d, interval
        by interval (the interval ends included, t0 not).
    nlp : dict
        ``{"x": w, "p": P, "f": f, "g": g}`` (casadi.MX), see the module notes.
    lbx, ubx : numpy.ndarray (n_w,)
        Bounds of the (scaled) decisions: commands in [0, c_max / U_SCALE_KPA] (or
        ``c_bounds``), states
        above ``stage.x_lb / x_scale``, slacks >= 0.
    lbg, ubg : numpy.ndarray (n_g,)
        Bounds of the constraints as built; the path rows hold threshold / sig_scale where
        active, -inf elsewhere (:meth:`signal_bounds` makes new ones).
    p_names : list of str
        Name of every entry of P.
    p_default : numpy.ndarray (n_P,)
        The default P: nominal model parameters, initial state (unscaled), exogenous
        samples.
    ix_p_model : numpy.ndarray (npar,) of int
        Indices of the model parameters in P.
    ix_p_x0 : numpy.ndarray (nx,) of int
        Indices of the initial state in P (model units, unscaled).
    ix_p_e : numpy.ndarray (ne, N*d) of int or None
        Indices of the exogenous samples in P; None when they are decisions.
    elastic : bool
        The path constraint has slacks (the elastic problem).
    objective : str
        ``"effort"``, ``"effort-l1"`` or ``"peak"``.
    ix_x : numpy.ndarray (N, d+1, nx) of int
        Scaled states (x / x_scale) in w at the start and the d collocation points of every
        interval; ``ix_x[k + 1, 0]`` IS ``ix_x[k, d]`` (the same variables: Radau's last
        point is the interval end); (N, 1, nx), the interval starts only, with multiple
        shooting.
    ix_z : numpy.ndarray (N, d, nz) of int
        Scaled algebraic variables (z / z_scale) at the collocation points; (N, 0, nz) with
        multiple shooting.
    ix_u : numpy.ndarray (nc, N+1) of int
        Scaled commands (control / U_SCALE_KPA: kPa / 10 kPa; control / ``stage.c_scale``
        when the stage model scales its controls) at ``t_grid``.
    ix_s : numpy.ndarray (N*d,) of int or None
        Elastic slacks of the path constraint at the collocation points, in units of
        ``sig_scale`` (10 mmHg); fixed at 0 where the constraint was inactive at the build.
    ix_S : int or None
        The peak slack (>= every slack, same units).
    ix_P : int or None
        The peak command ("peak" objective, not elastic): >= every scaled command.
    ix_e : numpy.ndarray (ne, N*d) of int or None
        Exogenous decisions (unscaled: G in G) at the collocation points; None when they
        are parameters.
    ig_dyn : numpy.ndarray (N*d*(nx+nz),) of int
        Collocation rows h_k ode / x_scale - sum_r C[r, j] X_r (X scaled) and
        alg / alg_scale: point q owns rows q (nx + nz) + (0 .. nx + nz - 1), its nx
        dynamics then its nz algebraic rows; empty with multiple shooting.
    ig_cont : numpy.ndarray ((N-1)*nx,) of int
        Continuity rows (multiple shooting): the (scaled) end state of interval k minus the
        start of k + 1; empty with collocation (the states are shared).
    ig_x0 : numpy.ndarray (nx,) of int
        Initial-state rows: x(t0) / x_scale - x0 / x_scale, x0 from P.
    ig_sig : numpy.ndarray (N*d,) of int
        Path rows: the signal / sig_scale (plus the slack when elastic) at every collocation
        point.
    ig_rate : numpy.ndarray (nc*N,) of int
        Rate-limit rows, command-major (command i, interval k at i N + k):
        (c_{k+1} - c_k) / (r_ref h_k) within +-rate / r_ref, c in kPa and r_ref the
        build-time rate limit (1 if it is not positive); with ``c_rate_bounds`` within
        [lower, upper] / r_ref, r_ref = max(-lower, upper) of the control.
    ig_elastic : numpy.ndarray (N*d,) of int or None
        Rows S - s_q >= 0 (elastic).
    ig_peak : numpy.ndarray (nc*(N+1),) of int or None
        Rows P - c >= 0, scaled ("peak" objective).
    E : casadi.MX or None
        The exogenous samples (ne, N*d) as an MX expression: of w (``ix_e``) when they are
        decisions, of P (``ix_p_e``) otherwise.
    effort_fun : casadi.Function
        w -> the effort without the smoothness term and not divided by J_ref: the Radau
        quadrature of the weighted c^2 (kPa^2 s), or of c for "effort-l1" (kPa s).
    signal_fun : casadi.Function
        (w, P) -> the path signal (N*d, 1) at the collocation points, unscaled (mmHg).
    J_ref : float
        Objective normalisation: c_max^2 (t_end - t0), kPa^2 s (c_max (t_end - t0),
        kPa s, for "effort-l1").
    c_max : float
        Command bound, kPa.
    sig_scale : float
        Path-signal scaling, mmHg per unit (``CONSTRAINT_SCALE_MMHG`` = 10).
    build_s : float
        Wall time of the build, s.
    dae : CirculationDAE or None
        The model (circulation problems; None for a generic stage model, like the next
        three).
    profile : GProfile or None
        G(t) of the default exogenous samples.
    settings : OCPSettings or None
        What is optimised.
    groups : list of list of str or None
        The bladders of each command.
    info : dict
        Caches and extras: ``"structured"`` (what :meth:`derivative_options` needs; absent
        with multiple shooting), ``"smooth_fun"`` (w -> the smoothness term of the
        objective), ``"objective_form"`` (the quadratic objective), ``"objective_extra"``
        (the nonlinear objective term of :meth:`add_terms`, if any), ``"J_ref"``
        (circulation problems), the derivative options of each mode used.
    ix_extra : numpy.ndarray of int
        The ``extra_decisions`` of :func:`collocate` (appended to w; empty by default).
    ig_extra : dict of str to numpy.ndarray
        Rows added by :meth:`add_terms`, by name (appended to g).
    """

    stage: StageModel
    t0: float
    t_end: float
    N: int
    h: float
    t_grid: np.ndarray  # N + 1 control / interval boundary times
    t_colloc: np.ndarray  # N * d collocation times
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    p_names: list[str]
    p_default: np.ndarray
    ix_p_model: np.ndarray
    ix_p_x0: np.ndarray
    ix_p_e: np.ndarray | None
    elastic: bool
    objective: str
    ix_x: np.ndarray
    ix_z: np.ndarray
    ix_u: np.ndarray
    ix_s: np.ndarray | None
    ix_S: int | None
    ix_P: int | None
    ix_e: np.ndarray | None
    ig_dyn: np.ndarray
    ig_cont: np.ndarray
    ig_x0: np.ndarray
    ig_sig: np.ndarray
    ig_rate: np.ndarray
    ig_elastic: np.ndarray | None
    ig_peak: np.ndarray | None
    E: ca.MX | None
    effort_fun: ca.Function  # w -> effort (kPa^2 s; kPa s for effort-l1)
    signal_fun: ca.Function  # (w, P) -> path signal at the collocation points
    J_ref: float
    c_max: float
    sig_scale: float = CONSTRAINT_SCALE_MMHG
    build_s: float = 0.0
    # circulation problems only
    dae: CirculationDAE | None = None
    profile: GProfile | None = None
    settings: OCPSettings | None = None
    groups: list[list[str]] | None = None
    info: dict = field(default_factory=dict)
    ix_extra: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    ig_extra: dict = field(default_factory=dict)

    @property
    def n_w(self) -> int:
        """Number of NLP variables."""
        return int(self.lbx.size)

    @property
    def n_g(self) -> int:
        """Number of NLP constraints."""
        return int(self.lbg.size)

    @property
    def c_scale(self) -> np.ndarray:
        """(nc,) scale of each control (``stage.c_scale``, default ``U_SCALE_KPA``)."""
        nc = self.ix_u.shape[0]
        return np.full(nc, U_SCALE_KPA) if self.stage.c_scale is None else np.asarray(self.stage.c_scale, dtype=float)

    #: the independent variable: "time" (s), or "phase" (beats) for antig.ocp.phase
    clock = "time"

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """The NLP's initial-state parameter (``P[ix_p_x0]``) for a model state ``x0``.

        The identity here; the phase clock appends its own states.

        Parameters
        ----------
        x0 : numpy.ndarray (nx,)
            Initial state of the model, model units.

        Returns
        -------
        numpy.ndarray
            The entries of ``P[ix_p_x0]`` (here ``x0`` as floats).
        """
        return np.asarray(x0, dtype=float)

    def knot_times(self, w: np.ndarray) -> np.ndarray:
        """Times of the control knots of a solution ``w``, s: :attr:`t_grid` here.

        (On the phase clock they are states of the solution.)

        Parameters
        ----------
        w : numpy.ndarray (n_w,)
            A decision vector (not read here).

        Returns
        -------
        numpy.ndarray (N+1,)
            The interval boundaries, s.
        """
        return self.t_grid

    def colloc_times(self, w: np.ndarray) -> np.ndarray:
        """Times of the collocation points of a solution ``w``, s: :attr:`t_colloc` here.

        Parameters
        ----------
        w : numpy.ndarray (n_w,)
            A decision vector (not read here).

        Returns
        -------
        numpy.ndarray (N*d,)
            The collocation times (interval ends included, t0 not), s.
        """
        return self.t_colloc

    def schedule_knots(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The command schedule of a solution ``w``: knot times (s) and commands (kPa).

        Here :attr:`t_grid` and :meth:`commands_kPa`; the phase clock reads its knot times
        from the solution.

        Parameters
        ----------
        w : numpy.ndarray (n_w,)
            A decision vector, scaled.

        Returns
        -------
        t : numpy.ndarray (n,)
            Increasing knot times from t0 to t_end, s.
        commands : numpy.ndarray (n_groups, n)
            The commands at ``t``, kPa.
        """
        return self.t_grid, self.commands_kPa(w)

    def commands_kPa(self, w: np.ndarray) -> np.ndarray:
        """(n_groups, N+1) command values, kPa (control units).

        Parameters
        ----------
        w : numpy.ndarray
            A decision vector (n_w entries, any shape), scaled.

        Returns
        -------
        numpy.ndarray (n_groups, N+1)
            ``w[ix_u] * c_scale`` (``U_SCALE_KPA`` by default): the controls at
            ``t_grid``, kPa for the suit commands.
        """
        return np.asarray(w).ravel()[self.ix_u] * self.c_scale[:, None]

    def resolved_derivatives(self, mode: str = "auto") -> str:
        """The derivative mode that ``mode`` means for this NLP ("auto" resolved).

        "auto" is "compiled" when a C compiler is found and either the NLP has
        ``COMPILE_FROM_INTERVALS`` intervals or more (the compile pays for itself within
        the first solve) or the point functions' library is already in the disk cache
        (no compile to pay); otherwise "structured". Without structured derivatives
        (multiple shooting) every mode is "automatic".

        Parameters
        ----------
        mode : {"auto", "structured", "compiled", "automatic"}
            As in :meth:`derivative_options`.

        Returns
        -------
        str
            "structured", "compiled" or "automatic".

        Raises
        ------
        ValueError
            For a mode not in ``DERIVATIVE_MODES``.
        """
        if mode not in DERIVATIVE_MODES:
            raise ValueError(f"unknown derivatives {mode!r}; expected one of {', '.join(DERIVATIVE_MODES)}")
        st = self.info.get("structured")
        if st is None:
            return "automatic"
        if mode != "auto":
            return mode
        if "auto_derivatives" not in self.info:  # decided once per NLP, as its functions are
            self.info["auto_derivatives"] = ("compiled" if c_compiler() is not None and (
                self.N >= COMPILE_FROM_INTERVALS or is_compiled(st.pf)) else "structured")
        return self.info["auto_derivatives"]

    def start_compile(self, mode: str = "auto", verbose: bool = False) -> bool:
        """Start compiling the point derivatives in the background, if ``mode`` compiles.

        :meth:`derivative_options` then waits for that compile instead of running its
        own: a caller does other work (the mesh sequence's coarse levels, which run on
        CasADi's virtual machine) while gcc runs.

        Parameters
        ----------
        mode : {"auto", "structured", "compiled", "automatic"}
            As in :meth:`derivative_options`.
        verbose : bool
            Print the compiler commands.

        Returns
        -------
        bool
            True when a compile is running (none when the mode does not compile, or the
            library is cached).

        Raises
        ------
        ValueError
            For a mode not in ``DERIVATIVE_MODES``.
        """
        if self.resolved_derivatives(mode) != "compiled":
            return False
        try:
            return compile_in_background(self.info["structured"].pf, verbose=verbose) is not None
        except (RuntimeError, OSError):
            return False  # derivative_options reports it (or, for "auto", falls back)

    def derivative_options(self, mode: str = "auto", verbose: bool = False) -> dict:
        """nlpsol options that give IPOPT the NLP's exact derivatives.

        ``mode``: "automatic" (none: CasADi differentiates the whole MX graph);
        "structured" (Jacobian and Hessian assembled from per-point SX derivatives, see
        :mod:`antig.ocp.derivatives`); "compiled" (the same, compiled to C with gcc and
        cached on disk); "auto" (:meth:`resolved_derivatives`). Multiple shooting has only
        "automatic".

        Parameters
        ----------
        mode : {"auto", "structured", "compiled", "automatic"}
            As above.
        verbose : bool
            Print the compiler command when "compiled" compiles.

        Returns
        -------
        dict
            nlpsol options ``grad_f``, ``jac_g``, ``hess_lag`` (casadi.Function), cached in
            ``info`` by mode; empty for "automatic" and with multiple shooting.

        Raises
        ------
        ValueError
            For a mode not in ``DERIVATIVE_MODES``, or (structured modes) an objective not
            quadratic in the decisions.
        RuntimeError
            For "compiled" without a C compiler (:func:`antig.ocp.derivatives.compiled`).
        """
        asked, mode = mode, self.resolved_derivatives(mode)
        if mode == "automatic":
            return {}
        st = self.info["structured"]
        key = ("derivative_options", mode)
        if key not in self.info:
            try:
                self.info[key] = st.options(compile_c=mode == "compiled", verbose=verbose)
            except (RuntimeError, OSError, subprocess.CalledProcessError) as err:
                if asked != "auto":
                    raise
                # "auto" only picked compiling for speed: a compiler that fails costs the
                # speed-up, not the solve
                warnings.warn(f"compiling the point derivatives failed ({err}); using structured derivatives",
                              RuntimeWarning, stacklevel=2)
                self.info["auto_derivatives"] = mode = "structured"
                key = ("derivative_options", mode)
                if key not in self.info:
                    self.info[key] = st.options(compile_c=False, verbose=verbose)
        return self.info[key]

    def add_terms(self, rows: dict | None = None, quadratic=None, linear=None, nonlinear: ca.MX | None = None) -> None:
        """Add problem-specific linear rows and objective terms to the NLP, in place.

        The NLP becomes f + 1/2 w' H w + q' w + ``nonlinear`` subject to the built rows and
        ``lower <= A w <= upper`` (appended to g, indices in :attr:`ig_extra`), in the
        scaled decisions w (``nlp["x"]``). The structured derivatives stay exact: the rows
        join the linear part of the Jacobian, H and q the quadratic objective, and the
        gradient and Hessian of ``nonlinear`` (CasADi's, meant for a term of a few
        decisions) are added to the assembled ones. Call it before the first
        :meth:`derivative_options` (later calls drop the cached options).

        Parameters
        ----------
        rows : dict of str to tuple, optional
            Name -> (A, lower, upper): a sparse matrix (n_rows, n_w) and the row bounds
            (numbers or arrays of n_rows).
        quadratic : scipy.sparse matrix (n_w, n_w), optional
            H, symmetric: the term 1/2 w' H w.
        linear : numpy.ndarray (n_w,), optional
            q: the term q' w.
        nonlinear : casadi.MX, optional
            A scalar expression of ``nlp["x"]`` (no NLP parameters).
        """
        w, P = self.nlp["x"], self.nlp["p"]
        form = self.info["objective_form"]
        if quadratic is not None:
            form.add_matrix(quadratic)
        if linear is not None:
            form.add_linear(np.arange(self.n_w), linear)
        extra = self.info.get("objective_extra")
        if nonlinear is not None:
            extra = nonlinear if extra is None else extra + nonlinear
            self.info["objective_extra"] = extra
        f = form.expression(w) if extra is None else form.expression(w) + extra
        g = self.nlp["g"]
        blocks = []
        for name, (A, lo, hi) in (rows or {}).items():
            A = sp.csc_matrix(A)
            n = A.shape[0]
            self.ig_extra[name] = self.n_g + np.arange(n)
            self.lbg = np.concatenate([self.lbg, np.broadcast_to(np.asarray(lo, dtype=float), (n,))])
            self.ubg = np.concatenate([self.ubg, np.broadcast_to(np.asarray(hi, dtype=float), (n,))])
            blocks.append(A)
        if blocks:
            A_new = sp.vstack(blocks, format="csc")
            g = ca.vertcat(g, ca.mtimes(_to_casadi(A_new), w))
        self.nlp = {"x": w, "p": P, "f": f, "g": g}
        st = self.info.get("structured")
        if st is not None:
            st.extend(g, sp.vstack([st.A] + blocks, format="csc") if blocks else st.A, extra)
        for key in [k for k in self.info if isinstance(k, tuple) and k[0] == "derivative_options"]:
            del self.info[key]

    # -- bounds that change without a rebuild --------------------------------------
    def signal_bounds(self, threshold, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lbg, ubg) with the path constraint ``y >= threshold`` where ``active``.

        ``threshold`` is a number or one value per collocation point (a local back-off).

        Parameters
        ----------
        threshold : float or numpy.ndarray (N*d,)
            Lower bound of the path signal, mmHg (signal units).
        active : numpy.ndarray (N*d,) of bool
            Where the constraint holds (e.g. :meth:`active_mask`); elsewhere its lower
            bound is -inf.

        Returns
        -------
        lbg, ubg : numpy.ndarray (n_g,)
            Copies of the built bounds with ``lbg[ig_sig]`` = threshold / sig_scale where
            ``active``. The elastic slacks' bounds (``lbx``/``ubx``) are not changed.
        """
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        lbg[self.ig_sig] = np.where(active, threshold / self.sig_scale, -np.inf)
        return lbg, ubg

    # -- circulation problems ------------------------------------------------------
    def active_mask(self, gz_colloc: np.ndarray | None = None) -> np.ndarray:
        """Where the path constraint holds (from_s, above_g), at the collocation times.

        Parameters
        ----------
        gz_colloc : numpy.ndarray (N*d,), optional
            G at the collocation times, G (default: the profile's, :meth:`exogenous`);
            read only when ``settings.above_g`` is set.

        Returns
        -------
        numpy.ndarray (N*d,) of bool
            ``t_colloc >= from_s`` and G > ``above_g`` (each when set); all True without
            settings (a generic stage model).
        """
        st = self.settings
        act = np.ones(self.t_colloc.size, dtype=bool)
        if st is None:
            return act
        if st.from_s is not None:
            act &= self.t_colloc >= st.from_s - 1e-12
        if st.above_g is not None:
            gz = self.exogenous(self.profile)[0] if gz_colloc is None else gz_colloc
            act &= gz > st.above_g
        return act

    def exogenous(self, profile: GProfile, pressure_breathing: bool | None = None) -> np.ndarray:
        """(2, N*d) exogenous samples (G, pbg mmHg) of ``profile`` at the collocation times.

        Circulation problems only (it needs ``dae``, and ``settings`` for the default of
        ``pressure_breathing``).

        Parameters
        ----------
        profile : GProfile
            G(t).
        pressure_breathing : bool, optional
            Whether the mask pressure follows its G schedule (default
            ``settings.pressure_breathing``); False: pbg = 0.

        Returns
        -------
        numpy.ndarray (2, N*d)
            Rows gz (G) and pbg (mmHg) at ``t_colloc``, the layout of ``P[ix_p_e]``; with
            G a decision (ne = 1) both rows are returned too.
        """
        pbg = self.settings.pressure_breathing if pressure_breathing is None else pressure_breathing
        dae = self.dae
        fu = ca.Function("u_fixed", [dae.t], [input_expressions(dae, profile, "none", pbg)])
        U = np.array(fu.map(self.t_colloc.size)(self.t_colloc))
        rows = [dae.index("u", "gz"), dae.index("u", "pbg")]
        return U[rows, :]

    def parameter_vector(self, params: dict[str, float] | None = None, profile: GProfile | None = None,
                         pressure_breathing: bool | None = None) -> np.ndarray:
        """Numeric P for new model parameter values and/or a new profile (same horizon).

        ``params`` maps ``dae.p_names`` to values; when any is given the resting state (the
        initial state) and ``reflex.p_set`` are recomputed with
        :func:`antig.model.steady.rest_state` for the new values (unless ``reflex.p_set``
        itself is given). The myogenic reference pressures stay the nominal model's.

        Parameters
        ----------
        params : dict of str to float, optional
            New model parameter values by name of ``dae.p_names`` (model units).
        profile : GProfile, optional
            A new G(t), sampled at ``t_colloc``; ignored when the exogenous inputs are
            decisions.
        pressure_breathing : bool, optional
            A new pressure-breathing switch for the samples (default
            ``settings.pressure_breathing``); ignored when the exogenous inputs are
            decisions.

        Returns
        -------
        numpy.ndarray (n_P,)
            ``p_default`` with the model parameters and the initial state (for ``params``)
            and the exogenous samples (for ``profile`` or ``pressure_breathing``) replaced.

        Raises
        ------
        KeyError
            A name of ``params`` that is not one of ``dae.p_names`` (:func:`variant_dae`).
        SteadyStateError
            No resting state for the new values (:func:`antig.model.steady.rest_state`).
        """
        P = self.p_default.copy()
        if params:
            d2 = variant_dae(self.dae, params)
            P[self.ix_p_model] = d2.p_values
            P[self.ix_p_x0] = d2.x_rest
        if self.ix_p_e is not None and (profile is not None or pressure_breathing is not None):
            P[self.ix_p_e] = self.exogenous(profile or self.profile, pressure_breathing)
        return P

    def initial_guess(self, x_of_t, z_of_t, u_of_t, P: np.ndarray | None = None,
                      threshold: float | None = None, active: np.ndarray | None = None) -> np.ndarray:
        """Decision vector from trajectories: callables t -> x (nx,), z (nz,), c (n_c,) kPa.

        The states are sampled at the state nodes (interval starts and, for collocation,
        the collocation points), the algebraic variables at the collocation points, the
        commands at ``t_grid`` (clipped to their bounds), all scaled. Exogenous decisions
        take the profile's G (when there is a profile); elastic slacks the violation of the
        path constraint by this guess (the peak slack their maximum); the peak command the
        largest command.

        Parameters
        ----------
        x_of_t : callable
            t (s) -> states (nx,), unscaled (model units).
        z_of_t : callable
            t -> algebraic variables (nz,), unscaled; not called when nz = 0 or with
            multiple shooting.
        u_of_t : callable
            t -> commands (n_c,), kPa.
        P : numpy.ndarray (n_P,), optional
            Parameters at which the path signal of the slack guess is evaluated (default
            ``p_default``).
        threshold : float, optional
            Path threshold of the slack guess, mmHg (default ``settings.min_mmHg``).
        active : numpy.ndarray (N*d,) of bool, optional
            Where the constraint holds for the slack guess (default :meth:`active_mask`).

        Returns
        -------
        numpy.ndarray (n_w,)
            The scaled decision vector, clipped to [lbx, ubx].
        """
        P = self.p_default if P is None else P
        w = np.zeros(self.n_w)
        tau = radau_matrices()[0]
        for k in range(self.N):
            for j in range(self.ix_x.shape[1]):
                t = self.t_grid[k] + tau[j] * (self.t_grid[k + 1] - self.t_grid[k])
                w[self.ix_x[k, j]] = np.asarray(x_of_t(t)) / self.stage.x_scale
                if j > 0 and self.ix_z.shape[1] and self.ix_z.shape[2]:
                    w[self.ix_z[k, j - 1]] = np.asarray(z_of_t(t)) / self.stage.z_scale
        for i in range(self.N + 1):  # clipped to the control bounds (default [0, c_max])
            iu = self.ix_u[:, i]
            w[iu] = np.clip(np.asarray(u_of_t(self.t_grid[i])) / self.c_scale, self.lbx[iu], self.ubx[iu])
        if self.ix_e is not None and self.profile is not None:
            w[self.ix_e] = self.exogenous(self.profile)[: self.ix_e.shape[0]]
        self._guess_slacks(w, P, threshold, active)
        if self.ix_P is not None:
            w[self.ix_P] = w[self.ix_u].max()
        return np.clip(w, self.lbx, self.ubx)

    def _guess_slacks(self, w: np.ndarray, P, threshold, active) -> None:
        # elastic problems: the slacks start at the guess's violation (in place)
        if self.ix_s is None:
            return
        sig = np.array(self.signal_fun(w, self.p_default if P is None else P)).ravel()
        thr = self.settings.min_mmHg if threshold is None else threshold
        act = self.active_mask() if active is None else active
        s = np.maximum(thr - sig, 0.0) * act
        w[self.ix_s] = s / self.sig_scale
        w[self.ix_S] = s.max() / self.sig_scale


def variant_dae(dae: CirculationDAE, params: dict[str, float]) -> CirculationDAE:
    """A copy of ``dae`` with new parameter values and the resting state (and
    ``reflex.p_set``, unless given) recomputed for them.

    The myogenic reference pressures (constants of the DAE) stay the nominal model's.

    Parameters
    ----------
    dae : CirculationDAE
        Beat-averaged, with its resting state (``x_rest``, ``z_rest``: Newton's start).
    params : dict of str to float
        New values by name of ``dae.p_names`` (model units).

    Returns
    -------
    CirculationDAE
        The copy: new ``p_values`` (``reflex.p_set`` the recomputed set point unless
        given) and ``x_rest``, ``z_rest`` its resting state.

    Raises
    ------
    KeyError
        A name that is not one of ``dae.p_names``.
    SteadyStateError
        If no resting state is found for the new values.
    """
    unknown = sorted(set(params) - set(dae.p_names))
    if unknown:
        raise KeyError(f"unknown model parameter(s) {', '.join(unknown)}; parameters: {', '.join(dae.p_names)}")
    d2 = dae.with_parameters(**{k: float(v) for k, v in params.items()})
    # Newton from the nominal resting state: near it for nearby parameter values. When a
    # full Newton step misses (the valves' closed branch can throw it far), walk to the new
    # values in 2, 4, then 8 equal parameter steps, each started from the last state.
    p_set0 = float(dae.p_values[dae.index("p", "reflex.p_set")])
    guess = (dae.x_rest, dae.z_rest, p_set0)
    try:
        x0, z0, p_set = rest_state(d2, guess=guess)
    except SteadyStateError:
        nominal = {k: float(dae.p_values[dae.index("p", k)]) for k in params}
        for steps in (2, 4, 8):
            try:
                g = guess
                for j in range(1, steps + 1):
                    dj = dae.with_parameters(**{k: nominal[k] + j / steps * (float(v) - nominal[k])
                                                for k, v in params.items()})
                    g = rest_state(dj, guess=g)
                x0, z0, p_set = g
                break
            except SteadyStateError:
                if steps == 8:
                    raise
    if "reflex.p_set" not in params:
        d2.p_values[dae.index("p", "reflex.p_set")] = p_set
    return replace(d2, x_rest=np.asarray(x0), z_rest=np.asarray(z0))


class _LinearRows:
    """Constraint blocks in order, with the linear part of each row in (w, P) as triplets."""

    def __init__(self, n_w: int, n_p: int):
        self.n_w, self.n_p, self.n = n_w, n_p, 0
        self.index: dict[str, np.ndarray] = {}
        self._lo, self._hi = [], []
        self._w, self._p = [], []

    def block(self, key: str, n: int, lo, hi) -> int:
        """Append ``n`` rows with bounds ``lo``/``hi``; returns the first row."""
        off = self.n
        self.index[key] = np.arange(off, off + n)
        self._lo.append(np.broadcast_to(np.asarray(lo, dtype=float), (n,)))
        self._hi.append(np.broadcast_to(np.asarray(hi, dtype=float), (n,)))
        self.n += n
        return off

    def rows(self, key: str) -> np.ndarray:
        return self.index[key]

    def add_w(self, rows, cols, coef):
        rows = np.asarray(rows).ravel()
        self._w.append((rows, np.asarray(cols).ravel(), np.broadcast_to(np.asarray(coef, dtype=float), rows.shape)))

    def add_p(self, rows, cols, coef):
        rows = np.asarray(rows).ravel()
        self._p.append((rows, np.asarray(cols).ravel(), np.broadcast_to(np.asarray(coef, dtype=float), rows.shape)))

    def _matrix(self, parts, n_cols):
        if not parts:
            return sp.csc_matrix((self.n, n_cols))
        r, c, v = (np.concatenate(a) for a in zip(*parts))
        m = sp.coo_matrix((v, (r, c)), shape=(self.n, n_cols)).tocsc()
        m.sum_duplicates()
        return m

    def matrices(self) -> tuple[sp.csc_matrix, sp.csc_matrix]:
        """(A, B): the linear parts in w and in P."""
        return self._matrix(self._w, self.n_w), self._matrix(self._p, self.n_p)

    def lbg(self) -> np.ndarray:
        return np.concatenate(self._lo) if self._lo else np.zeros(0)

    def ubg(self) -> np.ndarray:
        return np.concatenate(self._hi) if self._hi else np.zeros(0)


def _point_inputs(ix_x, ix_z, ix_u, ix_e, tau, nv: int, n_w: int) -> sp.csr_matrix:
    """T with v_all = T w: the scaled state, algebraic variables, command (linear between
    the interval ends) and exogenous decisions at every collocation point (point-major)."""
    N, _, nx = ix_x.shape
    d = len(tau) - 1
    nz = ix_z.shape[2]
    nc = ix_u.shape[0]
    q = np.arange(N * d)
    k, j = q // d, q % d + 1
    rows, cols, vals = [], [], []
    base = q[:, None] * nv
    rows.append(base + np.arange(nx))
    cols.append(ix_x[k, j])
    vals.append(np.ones((q.size, nx)))
    if nz:
        rows.append(base + nx + np.arange(nz))
        cols.append(ix_z[k, j - 1])
        vals.append(np.ones((q.size, nz)))
    for i in range(nc):
        rows += [base[:, 0] + nx + nz + i] * 2
        cols += [ix_u[i, k], ix_u[i, k + 1]]
        vals += [1.0 - tau[j], tau[j]]
    if ix_e is not None:
        ne = ix_e.shape[0]
        rows.append(base + nx + nz + nc + np.arange(ne))
        cols.append(ix_e.T)
        vals.append(np.ones((q.size, ne)))
    r = np.concatenate([np.ravel(a) for a in rows])
    c = np.concatenate([np.ravel(a) for a in cols])
    v = np.concatenate([np.ravel(a) for a in vals])
    keep = v != 0.0
    return sp.csr_matrix((v[keep], (r[keep], c[keep])), shape=(q.size * nv, n_w))


def _interval_function(stage: StageModel, tau, C, D, u_scale: float) -> ca.Function:
    """One Radau interval as an SX function (multiple shooting's step equations):
    (X scaled (nx, d+1), Z scaled (nz, d), ua, ub, E (ne, d), tc (d), h, P) ->
    (collocation residuals, end state scaled, signals)."""
    nx, nz, nc, ne, npar = stage.dims
    d = len(tau) - 1
    x_scale = np.asarray(stage.x_scale, dtype=float)
    z_scale = np.asarray(stage.z_scale, dtype=float) if nz else np.zeros(0)
    Xs, Zs = ca.SX.sym("X", nx, d + 1), ca.SX.sym("Z", nz, d)
    ua, ub = ca.SX.sym("ua", nc), ca.SX.sym("ub", nc)
    Es, tc, hs, Ps = ca.SX.sym("E", ne, d), ca.SX.sym("tc", d), ca.SX.sym("h"), ca.SX.sym("P", npar)
    Xk = [Xs[:, j] * x_scale for j in range(d + 1)]
    res, sigs = [], []
    for j in range(1, d + 1):
        cj = (ua + tau[j] * (ub - ua)) * u_scale
        zk = Zs[:, j - 1] * z_scale if nz else ca.SX(0, 1)
        ode, alg, sig = stage.f(tc[j - 1], Xk[j], zk, cj, Es[:, j - 1], Ps)
        xp = sum(C[r, j] * Xk[r] for r in range(d + 1))
        res.append((hs * ode - xp) / x_scale)
        if nz:
            res.append(alg / stage.alg_scale)
        sigs.append(sig)
    x_end = sum(D[r] * Xk[r] for r in range(d + 1)) / x_scale
    return ca.Function("interval", [Xs, Zs, ua, ub, Es, tc, hs, Ps], [ca.vertcat(*res), x_end, ca.vertcat(*sigs)])


class _QuadraticForm:
    """f(w) = 1/2 w' H w + q' w with H sparse symmetric, built from 2x2 blocks and linear terms."""

    def __init__(self, n: int):
        self.n = n
        self._r, self._c, self._v = [], [], []
        self.q = np.zeros(n)

    def copy(self) -> "_QuadraticForm":
        out = _QuadraticForm(self.n)
        out._r, out._c, out._v, out.q = list(self._r), list(self._c), list(self._v), self.q.copy()
        return out

    def add_pairs(self, ia, ib, m_aa, m_ab, m_bb):
        """Add sum_k [a b] [[m_aa, m_ab], [m_ab, m_bb]] [a b]' for the variable pairs (ia, ib)."""
        ia, ib = np.asarray(ia), np.asarray(ib)
        m_aa, m_ab, m_bb = (np.broadcast_to(np.asarray(m, dtype=float), ia.shape) for m in (m_aa, m_ab, m_bb))
        # 1/2 w' H w = the sum above: H holds twice the coefficients
        self._r += [ia, ia, ib, ib]
        self._c += [ia, ib, ia, ib]
        self._v += [2 * m_aa, 2 * m_ab, 2 * m_ab, 2 * m_bb]

    def add_linear(self, idx, coef):
        np.add.at(self.q, np.asarray(idx), np.asarray(coef, dtype=float))

    def add_matrix(self, H):
        """Add 1/2 w' H w for a symmetric sparse H (n, n)."""
        H = sp.coo_matrix(H)
        self._r.append(H.row.astype(np.int64))
        self._c.append(H.col.astype(np.int64))
        self._v.append(H.data.astype(float))

    @staticmethod
    def combine(parts) -> "_QuadraticForm":
        """sum of weight * form over (form, weight) pairs."""
        out = _QuadraticForm(parts[0][0].n)
        for f, wgt in parts:
            out._r += f._r
            out._c += f._c
            out._v += [v * wgt for v in f._v]
            out.q += wgt * f.q
        return out

    def hessian(self) -> sp.csc_matrix:
        if not self._r:
            return sp.csc_matrix((self.n, self.n))
        H = sp.coo_matrix((np.concatenate(self._v), (np.concatenate(self._r), np.concatenate(self._c))),
                          shape=(self.n, self.n)).tocsc()
        H.sum_duplicates()
        return H

    def expression(self, w: ca.MX) -> ca.MX:
        H = _to_casadi(self.hessian())
        return 0.5 * ca.dot(w, ca.mtimes(H, w)) + ca.dot(ca.DM(self.q), w)

    def gradient(self, w: ca.MX) -> ca.MX:
        return ca.mtimes(_to_casadi(self.hessian()), w) + ca.DM(self.q)


class _Structured:
    """What :meth:`Transcription.derivative_options` needs to assemble structured derivatives
    (``f`` is the objective as a :class:`_QuadraticForm`)."""

    def __init__(self, pf, T, S_rows, A, w, P, f, g, V, TQ, HQ, EQ, PQ, parallelization):
        self.pf, self.T, self.S_rows, self.A = pf, T, S_rows, A
        self.w, self.P, self.f, self.g = w, P, f, g
        self.args = (V, TQ, HQ, EQ, PQ)
        self.parallelization = parallelization
        self.f_extra = None  # a nonlinear objective term (Transcription.add_terms)
        self._sd = None

    def extend(self, g, A, f_extra):
        """New constraint expression, its linear part and the nonlinear objective term
        (rows appended after the built ones: S_rows stay valid)."""
        self.g, self.A, self.f_extra = g, A, f_extra
        self._sd = None

    def options(self, compile_c: bool = False, verbose: bool = False) -> dict:
        if self._sd is None:
            self._sd = StructuredDerivatives(self.pf, self.T, self.S_rows, self.A, self.f.hessian())
        sd = self._sd
        pf = compiled(self.pf, verbose=verbose) if compile_c else self.pf
        nr, n_pts = self.pf.nr, sd.n_pts
        rows = self.S_rows.ravel()

        def mu(lam_g):
            return ca.reshape(lam_g[[int(i) for i in rows]], nr, n_pts)

        f, grad_f, hess_f = self.f.expression(self.w), self.f.gradient(self.w), None
        if self.f_extra is not None:
            f = f + self.f_extra
            grad_f = grad_f + ca.gradient(self.f_extra, self.w)
            hess_f = ca.triu(ca.hessian(self.f_extra, self.w)[0])
        return sd.functions(self.w, self.P, self.g, f, self.args, mu, pf, self.parallelization,
                            grad_f=grad_f, hess_f=hess_f)


def effort_of(t: np.ndarray, commands_kPa: np.ndarray) -> float:
    """Effort (kPa^2 s) of sampled commands: trapezoid of the bladder mean of u^2.

    ``commands_kPa`` is (n_bladders, n_t) (or (n_t,) for one schedule).

    Parameters
    ----------
    t : numpy.ndarray (n_t,)
        Sample times, s.
    commands_kPa : numpy.ndarray (n_bladders, n_t) or (n_t,)
        Commands, kPa.

    Returns
    -------
    float
        The trapezoid integral over ``t`` of the mean over bladders of u^2, kPa^2 s.
    """
    c = np.atleast_2d(np.asarray(commands_kPa, dtype=float))
    return float(np.trapezoid(np.mean(c**2, axis=0), t))


def collocate(stage: StageModel, t0: float, t_end: float, N: int, *, p_default: np.ndarray,
              x0_default: np.ndarray, e_default: np.ndarray | None, c_max: float,
              rate_max_per_s: float, objective: str = "effort", smoothness: float = 0.0,
              elastic: bool = False, e_as_decision: bool = False,
              e_bounds: tuple[float, float] = (-np.inf, np.inf), threshold: float = 0.0,
              active: np.ndarray | None = None, elastic_effort_weight: float = 1e-4,
              t_grid: np.ndarray | None = None, shooting: bool = False,
              parallelization: str = "serial", c_bounds=None, c_rate_bounds=None,
              effort_weight: float = 1.0, extra_decisions: int = 0) -> Transcription:
    """Radau collocation NLP of a generic :class:`StageModel` (see the module notes).

    ``parallelization`` is the ``Function.map`` mode over the collocation points
    ("serial", "unroll", "thread", "openmp"); a speed hook for the benchmarks.

    The decisions are scaled: states by ``stage.x_scale``, algebraic variables by
    ``stage.z_scale``, controls by ``U_SCALE_KPA`` (10 per unit), slacks and the path
    signal by ``CONSTRAINT_SCALE_MMHG`` (10 per unit).

    Parameters
    ----------
    stage : StageModel
    t0, t_end : float
        Horizon.
    N : int
        Intervals.
    p_default, x0_default : numpy.ndarray
        Nominal parameters and initial state (unscaled): the default of the NLP parameter.
    e_default : numpy.ndarray or None
        (ne, N*d) exogenous samples (the default parameter; or the initial guess when
        ``e_as_decision``).
    c_max, rate_max_per_s : float
        Control bound and rate limit (control units, per second); an infinite rate limit
        (without ``c_rate_bounds``) adds no rate rows.
    objective : {"effort", "effort-l1", "peak"}
    smoothness : float
        Weight of the mean integral (dc/dt)^2.
    elastic : bool
        Slacks on the path constraint; minimise the peak violation, then its integral, then
        a tiny effort.
    e_as_decision : bool
        Make the exogenous samples decisions (bounded by ``e_bounds``) instead of parameters.
    e_bounds : tuple of float
        (lower, upper) bound of the exogenous decisions (unscaled; G for the circulation
        problems); used only with ``e_as_decision``.
    threshold : float
        Path-constraint threshold (signal units), where ``active`` (default everywhere).
    active : numpy.ndarray (N*d,) of bool, optional
        Where the path constraint holds at the collocation times (default everywhere);
        elsewhere its lower bound is -inf and, when elastic, the slack is fixed at 0.
    elastic_effort_weight : float
        Weight of the normalised effort (effort + smoothness) / J_ref in the elastic
        objective (after the peak slack and 0.1 of the slacks' mean).
    t_grid : numpy.ndarray, optional
        N + 1 increasing interval boundaries from t0 to t_end (default uniform), e.g. from
        :func:`mesh`.
    shooting : bool
        Multiple shooting instead of collocation: the decisions are the states at the
        interval starts and the controls; each interval is integrated by ONE step of the
        same Radau IIA method (order 5), its stage values found by Newton's method inside
        the NLP function (``casadi.rootfinder``, derivatives by the implicit-function
        theorem); the path constraint holds at that step's stage points (the same points
        as the collocation). Same discrete solution as collocation, a smaller and denser NLP.
    parallelization : {"serial", "unroll", "thread", "openmp"}
        ``Function.map`` mode of the point functions and their structured derivatives
        (collocation only; see above).
    c_bounds : tuple of (float or array_like (nc,)), optional
        (lower, upper) bounds of each control (control units); default ``(0, c_max)`` for
        every control. E.g. a G control of the maneuver problems: [min_g, max_g].
    c_rate_bounds : tuple of (float or array_like (nc,)), optional
        (lower, upper) bounds of each control's rate (c_{k+1} - c_k) / h_k (control units
        per second); default ``(-rate_max_per_s, rate_max_per_s)``. The rate rows of a
        control are scaled by r_ref = max(-lower, upper) (1 if that is not positive).
    effort_weight : float
        Weight of the normalised (effort + smoothness) / J_ref in the objective
        ("effort" and "effort-l1" only; 1 by default).
    extra_decisions : int
        Number of extra decisions appended to w (``ix_extra``), unbounded and absent from
        the objective and constraints until the caller bounds them (``lbx``/``ubx``) and
        uses them (:meth:`Transcription.add_terms`), e.g. the plateau G of a maneuver.

    Returns
    -------
    Transcription
        The NLP; ``dae``, ``profile``, ``settings`` and ``groups`` are None.

    Raises
    ------
    ValueError
        If ``t_grid`` does not hold N + 1 strictly increasing times.
    """
    started = time.perf_counter()
    nx, nz, nc, ne, npar = stage.dims
    d = DEGREE
    tau, C, D, B = radau_matrices(d)
    t_grid = t0 + (t_end - t0) / N * np.arange(N + 1) if t_grid is None else np.asarray(t_grid, dtype=float)
    if t_grid.size != N + 1 or np.any(np.diff(t_grid) <= 0):
        raise ValueError("t_grid must hold N + 1 increasing times")
    hk = np.diff(t_grid)
    h = float(hk.max())
    t_col = np.array([t_grid[k] + tau[j] * hk[k] for k in range(N) for j in range(1, d + 1)])
    x_scale = np.asarray(stage.x_scale, dtype=float)
    z_scale = np.asarray(stage.z_scale, dtype=float) if nz else np.zeros(0)
    cw = np.full(nc, 1.0 / nc) if stage.c_weights is None else np.asarray(stage.c_weights, dtype=float)
    # control scaling: one number (U_SCALE_KPA) unless the stage model gives one per control
    us = np.full(nc, U_SCALE_KPA) if stage.c_scale is None else np.asarray(stage.c_scale, dtype=float)
    u_scale = U_SCALE_KPA if stage.c_scale is None else ca.DM(us)
    active = np.ones(N * d, dtype=bool) if active is None else np.asarray(active, dtype=bool)

    nw = 0

    def take(n):
        nonlocal nw
        idx = np.arange(nw, nw + n)
        nw += n
        return idx

    n_node = 1 if shooting else d + 1
    ix_x = np.zeros((N, n_node, nx), dtype=int)
    ix_z = np.zeros((N, 0 if shooting else d, nz), dtype=int)
    for k in range(N):
        for j in range(n_node):
            if k > 0 and j == 0 and not shooting:
                # Radau's last point is the interval end (tau = 1): the next interval starts
                # on the SAME variables, no copy joined by continuity rows (a quarter fewer
                # variables; IPOPT's time per iteration is unchanged on ror-7g, MUMPS
                # eliminated the copies anyway)
                ix_x[k, 0] = ix_x[k - 1, d]
            else:
                ix_x[k, j] = take(nx)
        for j in range(ix_z.shape[1]):
            ix_z[k, j] = take(nz)
    ix_u = take(nc * (N + 1)).reshape(nc, N + 1)
    ix_e = take(ne * N * d).reshape(N * d, ne).T if e_as_decision else None
    ix_s = take(N * d) if elastic else None
    ix_S = int(take(1)[0]) if elastic else None
    ix_P = int(take(1)[0]) if (objective == "peak" and not elastic) else None
    ix_extra = take(int(extra_decisions))
    w_sym = ca.MX.sym("w", nw)

    # parameter vector: model p, x0, exogenous samples
    p_names = list(stage.p_names) + [f"x0.{n}" for n in stage.x_names]
    n_P = npar + nx + (0 if e_as_decision else ne * N * d)
    ix_p_model = np.arange(npar)
    ix_p_x0 = np.arange(npar, npar + nx)
    ix_p_e = None if e_as_decision else (npar + nx + np.arange(ne * N * d)).reshape(N * d, ne).T
    if not e_as_decision:
        p_names += [f"{stage.e_names[i]}[{k}]" for k in range(N * d) for i in range(ne)]
    P_sym = ca.MX.sym("p", n_P)
    P_default = np.zeros(n_P)
    P_default[ix_p_model] = p_default
    P_default[ix_p_x0] = x0_default
    if ix_p_e is not None:
        P_default[ix_p_e] = e_default

    def W(idx):
        return w_sym[[int(i) for i in np.atleast_1d(idx).ravel()]]

    lbx = np.full(nw, -np.inf)
    ubx = np.full(nw, np.inf)
    if c_bounds is None and stage.c_scale is None:
        lbx[ix_u.ravel()] = 0.0
        ubx[ix_u.ravel()] = c_max / U_SCALE_KPA
    else:
        c_lo, c_hi = (np.broadcast_to(np.asarray(b, dtype=float), (nc,)) for b in (c_bounds or (0.0, c_max)))
        lbx[ix_u] = (c_lo / us)[:, None]
        ubx[ix_u] = (c_hi / us)[:, None]
    xlb = np.asarray(stage.x_lb, dtype=float) / x_scale
    for k in range(N):
        for j in range(n_node):
            lbx[ix_x[k, j]] = xlb
    if e_as_decision:
        lbx[ix_e.ravel()] = e_bounds[0]
        ubx[ix_e.ravel()] = e_bounds[1]
    if elastic:
        lbx[ix_s] = 0.0
        lbx[ix_S] = 0.0
    if ix_P is not None:
        lbx[ix_P] = 0.0
        ubx[ix_P] = c_max / U_SCALE_KPA

    # --- constraints: g = S y + A w + B P ------------------------------------------
    # y holds the nonlinear outputs, everything else is linear in (w, P): collocation puts
    # the stage model's outputs at each collocation point q in y (R[:, q] = h ode / x_scale,
    # alg / alg_scale, signal / CONSTRAINT_SCALE_MMHG); multiple shooting the interval end
    # states and the signals at the step's stage points. The split gives the structured
    # derivatives of antig.ocp.derivatives.
    ua = ca.SX.sym("ua", nc)  # scaled controls at the interval ends
    ub = ca.SX.sym("ub", nc)
    hs = ca.SX.sym("h")
    if e_as_decision:
        E = ca.reshape(W(ix_e.T), ne, N * d)
    else:
        E = ca.reshape(P_sym[[int(i) for i in ix_p_e.T.ravel()]], ne, N * d)
    Pm = P_sym[[int(i) for i in ix_p_model]] if npar else ca.MX(0, 1)
    n_pts = N * d
    lin = _LinearRows(nw, n_P)
    if shooting:
        F_int = _interval_function(stage, tau, C, D, u_scale)
        # stage values V = (X_1..X_d, Z_1..Z_d) (scaled) solved from the collocation
        # equations of the interval, given x_k; guess: x_k held, z at its guess
        V = ca.SX.sym("V", nx * d + nz * d)
        xk_s = ca.SX.sym("xk", nx)
        Es, tc, Ps = ca.SX.sym("E", ne, d), ca.SX.sym("tc", d), ca.SX.sym("P", npar)
        XsV = ca.horzcat(xk_s, ca.reshape(V[: nx * d], nx, d))
        ZsV = ca.reshape(V[nx * d:], nz, d) if nz else ca.SX(0, d)
        rV, xeV, sV = F_int(XsV, ZsV, ua, ub, Es, tc, hs, Ps)
        G = ca.Function("step_eq", [V, xk_s, ua, ub, Es, tc, hs, Ps], [rV, xeV, sV])
        step = ca.rootfinder("radau_step", "newton", G, {"abstol": 1e-12, "max_iter": 30,
                                                         "linear_solver": "csparse", "error_on_fail": False,
                                                         # IPOPT cuts a trial step whose Newton solve
                                                         # fails (NaN): no input dumps on stderr
                                                         "show_eval_warnings": False})
        z_guess = np.zeros(0) if not nz else (np.ones(nz) if stage.z_guess is None
                                                else np.asarray(stage.z_guess, dtype=float) / z_scale)
        XN = ca.horzcat(*[W(ix_x[k, 0]) for k in range(N)])
        UA = ca.horzcat(*[W(ix_u[:, k]) for k in range(N)])
        UB = ca.horzcat(*[W(ix_u[:, k + 1]) for k in range(N)])
        HK = ca.DM(hk).T
        V0 = ca.vertcat(ca.repmat(XN, d, 1), ca.repmat(ca.DM(z_guess), d, N))
        TC = ca.DM(t_col.reshape(N, d).T)
        _, XE, SIG = step.map(N, "serial")(V0, XN, UA, UB, E, TC, HK, ca.repmat(Pm, 1, N))
        sig_all = ca.vec(SIG)  # collocation order
        y = ca.vertcat(ca.vec(XE[:, :N - 1]), sig_all / CONSTRAINT_SCALE_MMHG)
        y_rows = []  # filled below: the g row of each entry of y
        pf = None
    else:
        pf = point_functions(stage, u_scale, CONSTRAINT_SCALE_MMHG, e_as_decision)
        nv, nr = pf.nv, pf.nr
        T = _point_inputs(ix_x, ix_z, ix_u, ix_e, tau, nv, nw)
        T_dm = _to_casadi(T)
        Vall = ca.reshape(ca.mtimes(T_dm, w_sym), nv, n_pts)
        TQ = ca.DM(t_col).T
        HQ = ca.DM(np.repeat(hk, d)).T
        EQ = ca.MX(0, n_pts) if e_as_decision else E
        PQ = ca.repmat(Pm, 1, n_pts)
        R = pf.r.map(n_pts, parallelization)(Vall, TQ, HQ, EQ, PQ)
        sig_all = ca.vec(R[nr - 1, :]) * CONSTRAINT_SCALE_MMHG
        y = ca.vec(R)
        # dynamics and algebraic rows: point q owns rows q (nx + nz) + (0..nx+nz-1) of "dyn"
        q = np.arange(n_pts)
        kq, jq = q // d, q % d + 1
        lin.block("dyn", n_pts * (nx + nz), 0.0, 0.0)
        S_rows = np.zeros((n_pts, nr), dtype=np.int64)
        S_rows[:, :nx + nz] = q[:, None] * (nx + nz) + np.arange(nx + nz)
        # minus the collocation polynomial's derivative: sum_r C[r, j] X_r (scaled)
        for r in range(d + 1):
            rows = (q[:, None] * (nx + nz) + np.arange(nx)).ravel()
            lin.add_w(rows, ix_x[kq, r].ravel(), np.repeat(-C[r, jq], nx))
    # continuity (multiple shooting): the end state of interval k = start of k + 1;
    # collocation shares the variables instead (above)
    if N > 1 and shooting:
        k = np.repeat(np.arange(N - 1), nx)
        i = np.tile(np.arange(nx), N - 1)
        off = lin.block("cont", (N - 1) * nx, 0.0, 0.0)
        rows = off + k * nx + i
        lin.add_w(rows, ix_x[k + 1, 0, i], -1.0)
    else:
        lin.block("cont", 0, 0.0, 0.0)
    off = lin.block("x0", nx, 0.0, 0.0)
    lin.add_w(off + np.arange(nx), ix_x[0, 0], 1.0)
    lin.add_p(off + np.arange(nx), ix_p_x0, -1.0 / x_scale)
    off_sig = lin.block("sig", n_pts, np.where(active, threshold / CONSTRAINT_SCALE_MMHG, -np.inf), np.inf)
    if elastic:
        lin.add_w(off_sig + np.arange(n_pts), ix_s, 1.0)
    if shooting:
        y_rows = np.concatenate([lin.rows("cont"), off_sig + np.arange(n_pts)])
    else:
        S_rows[:, nr - 1] = off_sig + np.arange(n_pts)
        y_rows = S_rows.ravel()
    # rate limit on the control, linear: du_k / (r_ref h_k) within [lower, upper] / r_ref
    # (r_ref the build-time rate bound of the control, so the rows are O(1) and a new rate
    # is a change of bounds)
    # (no rows for an infinite rate_max_per_s: the caller adds its own, e.g. the phase clock's)
    r_lo, r_hi = (np.broadcast_to(np.asarray(b, dtype=float), (nc,)) for b in
                  ((-rate_max_per_s, rate_max_per_s) if c_rate_bounds is None else c_rate_bounds))
    if c_rate_bounds is None and not np.isfinite(rate_max_per_s):
        lin.block("rate", 0, 0.0, 0.0)
    else:
        r_ref = np.maximum(-r_lo, r_hi)
        r_ref = np.where(r_ref > 0, r_ref, 1.0)
        ci, kk = np.repeat(np.arange(nc), N), np.tile(np.arange(N), nc)
        off = lin.block("rate", nc * N, (r_lo / r_ref)[ci], (r_hi / r_ref)[ci])
        coef = us[ci] / (r_ref[ci] * hk[kk])
        lin.add_w(off + np.arange(nc * N), ix_u[ci, kk + 1], coef)
        lin.add_w(off + np.arange(nc * N), ix_u[ci, kk], -coef)
    # objective: explicit quadratic form f = 1/2 w' H_f w + q_f' w (its gradient and
    # constant Hessian need no automatic differentiation: that cost more than the whole
    # NLP at 1000 intervals). Effort: the Radau quadrature of c^2 (exact for the
    # piecewise-quadratic integrand) per interval and control, with c linear between the
    # interval ends a = u_k, b = u_k+1 (scaled); l1 effort: of c; smoothness:
    # smoothness * sum (U (b - a))^2 / h / nc.
    ci, kk = np.repeat(np.arange(nc), N), np.tile(np.arange(N), nc)
    ia, ib = ix_u[ci, kk], ix_u[ci, kk + 1]
    wq = hk[kk] * cw[ci]
    quad = _QuadraticForm(nw)
    if objective == "effort-l1":
        quad.add_linear(ia, wq * us[ci] * np.sum(B[1:] * (1 - tau[1:])))
        quad.add_linear(ib, wq * us[ci] * np.sum(B[1:] * tau[1:]))
    else:
        m_aa, m_ab, m_bb = (np.sum(B[1:] * v) for v in ((1 - tau[1:]) ** 2, (1 - tau[1:]) * tau[1:], tau[1:] ** 2))
        quad.add_pairs(ia, ib, wq * us[ci]**2 * m_aa, wq * us[ci]**2 * m_ab, wq * us[ci]**2 * m_bb)
    effort_q = quad.copy()
    smooth_q = _QuadraticForm(nw)
    c_sm = smoothness * us[ci]**2 / hk[kk] / nc
    smooth_q.add_pairs(ia, ib, c_sm, -c_sm, c_sm)
    J_ref = (c_max if objective == "effort-l1" else c_max**2) * (t_end - t0)
    if elastic:
        off = lin.block("elastic", n_pts, 0.0, np.inf)
        lin.add_w(off + np.arange(n_pts), np.full(n_pts, ix_S), 1.0)
        lin.add_w(off + np.arange(n_pts), ix_s, -1.0)
        ubx[ix_s[~active]] = 0.0
        # peak slack, then 0.1 of the time-mean slack (mmHg, scaled), then a tiny effort
        qw = np.concatenate([hk[k] * B[1:] for k in range(N)])
        obj_q = _QuadraticForm.combine([(effort_q, elastic_effort_weight / J_ref), (smooth_q, elastic_effort_weight / J_ref)])
        obj_q.add_linear(np.array([ix_S]), np.array([1.0]))
        obj_q.add_linear(ix_s, 0.1 * qw / (t_end - t0))
    elif ix_P is not None:
        off = lin.block("peak", nc * (N + 1), 0.0, np.inf)
        lin.add_w(off + np.arange(nc * (N + 1)), np.full(nc * (N + 1), ix_P), 1.0)
        lin.add_w(off + np.arange(nc * (N + 1)), ix_u.ravel(), -1.0)
        obj_q = _QuadraticForm.combine([(effort_q, 1e-3 / J_ref), (smooth_q, 1e-3 / J_ref)])
        obj_q.add_linear(np.array([ix_P]), np.array([1.0]))
    else:
        obj_q = _QuadraticForm.combine([(effort_q, effort_weight / J_ref), (smooth_q, effort_weight / J_ref)])
    obj = obj_q.expression(w_sym)
    effort = effort_q.expression(w_sym)
    smooth = smooth_q.expression(w_sym)
    A, Bp = lin.matrices()
    Sy = sp.csc_matrix((np.ones(len(y_rows)), (np.asarray(y_rows), np.arange(len(y_rows)))),
                       shape=(lin.n, int(y.numel())))
    g = ca.mtimes(_to_casadi(Sy), y) + ca.mtimes(_to_casadi(A), w_sym) + ca.mtimes(_to_casadi(Bp), P_sym)
    nlp = {"x": w_sym, "p": P_sym, "f": obj, "g": g}
    ig = lin.index
    tr = Transcription(
        stage=stage, t0=t0, t_end=t_end, N=N, h=h, t_grid=t_grid, t_colloc=t_col, nlp=nlp,
        lbx=lbx, ubx=ubx, lbg=lin.lbg(), ubg=lin.ubg(), p_names=p_names,
        p_default=P_default, ix_p_model=ix_p_model, ix_p_x0=ix_p_x0, ix_p_e=ix_p_e, elastic=elastic,
        objective=objective, ix_x=ix_x, ix_z=ix_z, ix_u=ix_u, ix_s=ix_s, ix_S=ix_S, ix_P=ix_P,
        ix_e=ix_e, ix_extra=ix_extra, ig_dyn=ig.get("dyn", np.zeros(0, dtype=int)), ig_cont=ig["cont"], ig_x0=ig["x0"],
        ig_sig=ig["sig"], ig_rate=ig["rate"], ig_elastic=ig.get("elastic"), ig_peak=ig.get("peak"), E=E,
        effort_fun=ca.Function("effort", [w_sym], [effort]),
        signal_fun=ca.Function("signal", [w_sym, P_sym], [sig_all]),
        J_ref=J_ref, c_max=c_max,
    )
    tr.info["smooth_fun"] = ca.Function("smooth", [w_sym], [smooth])
    tr.info["shooting"] = bool(shooting)
    tr.info["objective_form"] = obj_q  # the quadratic objective (Transcription.add_terms extends it)
    if pf is not None:
        tr.info["structured"] = _Structured(pf, T, S_rows, A, w_sym, P_sym, obj_q, g, Vall, TQ, HQ, EQ, PQ,
                                            parallelization)
    tr.build_s = time.perf_counter() - started
    return tr


def mesh(t0: float, t_end: float, N: int, breakpoints=()) -> np.ndarray:
    """N + 1 interval boundaries on [t0, t_end] that include the ``breakpoints`` inside it.

    The segments between breakpoints get intervals in proportion to their length (at least
    one each; largest remainders), uniform within a segment. Breakpoints closer than a
    tenth of the uniform step to another are merged; when there are more segments than
    N / 2, only the first breakpoints (in the given order) are kept.

    Parameters
    ----------
    t0, t_end : float
        Horizon, s.
    N : int
        Number of intervals.
    breakpoints : iterable of float
        Times to put on the grid, s (e.g. the G profile's knots and ``from_s``); those
        outside (t0, t_end) are ignored.

    Returns
    -------
    numpy.ndarray (N+1,)
        Increasing boundaries, from t0 to t_end.
    """
    h = (t_end - t0) / N
    pts = [t0, t_end]
    for b in breakpoints:
        if len(pts) - 1 >= N // 2:
            break
        if t0 < b < t_end and min(abs(b - q) for q in pts) > 0.1 * h:
            pts.append(float(b))
    pts = np.array(sorted(pts))
    lens = np.diff(pts)
    share = N * lens / (t_end - t0)
    n = np.maximum(1, np.floor(share).astype(int))
    while n.sum() < N:
        n[int(np.argmax(share - n))] += 1
    while n.sum() > N:
        i = int(np.argmax(np.where(n > 1, n - share, -np.inf)))
        n[i] -= 1
    grid = [t0]
    for a, b, m in zip(pts[:-1], pts[1:], n):
        grid += list(a + (b - a) * np.arange(1, m + 1) / m)
    out = np.array(grid)
    out[-1] = t_end
    return out


class _SymbolicG:
    """Stands in for a GProfile inside :func:`antig.simulate.input_expressions`: G = a symbol."""

    def __init__(self, gz):
        self.gz = gz

    def __call__(self, t):
        return self.gz


def circulation_stage(dae: CirculationDAE, settings: OCPSettings, groups: list[list[str]],
                      g_as_decision: bool = False, g_control: bool = False, suit="none") -> StageModel:
    """The beat-averaged circulation DAE as a :class:`StageModel`.

    Controls: one suit command (kPa) per bladder group; exogenous: ``[gz, pbg]`` (G, mmHg),
    or ``[gz]`` with pressure breathing following its G law when G is a decision;
    parameters ``dae.p``; path signal ``dae.outputs[settings.signal]``.

    With ``g_control`` (the maneuver-limit problems, :mod:`antig.ocp.maneuver`) G is the
    LAST control instead (piecewise linear on the control grid like the commands; the
    controls are the groups' commands, then G) and there are no exogenous inputs; every
    input that depends on G (the given ``suit``'s law, e.g. the standard G-valve, and
    pressure breathing when ``settings.pressure_breathing``) follows it through
    :func:`antig.simulate.input_expressions`, the input law of ``antig simulate``; the
    bladders of ``groups`` (possibly none) take their command from the controls.

    Parameters
    ----------
    dae : CirculationDAE
        Beat-averaged; its inputs are ``gz``, ``pbg`` and ``suit_cmd_<bladder>``.
    settings : OCPSettings
        Read: ``signal`` and, with G a decision, ``pressure_breathing``.
    groups : list of list of str
        The bladders driven by each control (every bladder of the DAE in one group).
    g_as_decision : bool
        G is a decision (exogenous ``[gz]``) rather than a parameter (``[gz, pbg]``).
    g_control : bool
        G is the last control (see above); ``g_as_decision`` is then ignored.
    suit : {"none", "standard"} or SuitSchedule
        With ``g_control``: the law of the bladders outside ``groups`` (a function of t and
        G); ignored otherwise.

    Returns
    -------
    StageModel
        Scaled by ``dae.x_nominal`` and ``dae.z_nominal`` (algebraic residuals by 10); the
        volume states ``V_*`` bounded below by 1e-3 mL; control weights the groups'
        shares of the bladders (0 for a G control: it has no effort); ``z_guess`` the
        resting algebraic state (``dae.z_rest``).

    Raises
    ------
    ValueError
        If ``settings.signal`` is not an output of the DAE, or the DAE has an input other
        than ``gz``, ``pbg`` and the suit commands.
    """
    if settings.signal not in dae.outputs:
        raise ValueError(f"unknown constraint signal {settings.signal!r}")
    ng = len(groups)
    group_of = {b: i for i, grp in enumerate(groups) for b in grp}
    if g_control:
        other = [n for n in dae.u_names if n not in ("gz", "pbg") and not n.startswith("suit_cmd_")]
        if other:
            raise ValueError(f"input {other[0]!r} of the DAE has no role in the optimisation")
        c = ca.SX.sym("c", ng + 1)
        e = ca.SX.sym("e", 0)
        u = ca.vertsplit(input_expressions(dae, _SymbolicG(c[ng]), suit, settings.pressure_breathing))
        for b, i in group_of.items():
            u[dae.index("u", f"suit_cmd_{b}")] = units.convert(c[i], "kPa", "mmHg")
    else:
        c = ca.SX.sym("c", ng)
        e = ca.SX.sym("e", 1 if g_as_decision else 2)
        gz = e[0]
        if g_as_decision:
            pbg = suit_laws.pressure_breathing(dae.spec.suit, gz) if settings.pressure_breathing else ca.SX(0)
        else:
            pbg = e[1]
        u = []
        for name in dae.u_names:
            if name == "gz":
                u.append(gz)
            elif name == "pbg":
                u.append(pbg)
            elif name.startswith("suit_cmd_"):
                u.append(units.convert(c[group_of[name[len("suit_cmd_"):]]], "kPa", "mmHg"))
            else:
                raise ValueError(f"input {name!r} of the DAE has no role in the optimisation")
    fd = ca.Function("dae", [dae.t, dae.x, dae.z, dae.u, dae.p],
                     [dae.ode, dae.alg, dae.outputs[settings.signal]])
    ode, alg, sig = fd(dae.t, dae.x, dae.z, ca.vertcat(*u), dae.p)
    f = ca.Function("stage", [dae.t, dae.x, dae.z, c, e, dae.p], [ode, alg, sig])
    n_bl = sum(len(g) for g in groups)
    c_weights = np.array([len(g) / n_bl for g in groups])
    c_scale = None
    if g_control:  # G has no effort, and is not scaled (G ~ 1-10)
        c_weights = np.append(c_weights, 0.0)
        c_scale = np.append(np.full(ng, U_SCALE_KPA), 1.0)
    x_lb = np.array([1e-3 if n.startswith("V_") else -np.inf for n in dae.x_names])
    return StageModel(
        f=f, x_scale=np.asarray(dae.x_nominal, dtype=float),
        z_scale=np.asarray(dae.z_nominal, dtype=float) if dae.z.numel() else np.zeros(0),
        x_lb=x_lb,
        alg_scale=10.0, z_guess=None if dae.z_rest is None else np.asarray(dae.z_rest, dtype=float),
        c_weights=c_weights, c_scale=c_scale,
        x_names=list(dae.x_names), e_names=[] if g_control else (["gz"] if g_as_decision else ["gz", "pbg"]),
        p_names=list(dae.p_names),
    )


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
        from .phase import build_phase_transcription

        return build_phase_transcription(dae, profile, settings, t0, t_end, elastic=elastic,
                                         elastic_effort_weight=elastic_effort_weight,
                                         parallelization=parallelization)
    bladders = list(dae.spec.suit.bladders)
    if not bladders:
        raise ValueError(f"model {dae.spec.name} has no suit bladders to optimise")
    if dae.x_rest is None:
        raise ValueError("the DAE has no resting state")
    groups = [bladders] if settings.bladders == "shared" else [[b] for b in bladders]
    stage = circulation_stage(dae, settings, groups, g_as_decision)
    N = int(settings.intervals)
    # interval boundaries on the profile's knots (G corners: G is smooth inside every
    # interval) and on the start of the path constraint (it then holds from from_s exactly)
    brk = [float(t) for t in np.asarray(profile.knots[0], dtype=float)]
    if settings.from_s is not None:
        brk.append(float(settings.from_s))
    t_grid = mesh(t0, t_end, N, brk)
    tau = radau_matrices()[0]
    hk = np.diff(t_grid)
    t_col = np.array([t_grid[k] + tau[j] * hk[k] for k in range(N) for j in range(1, DEGREE + 1)])
    fu = ca.Function("u_fixed", [dae.t], [input_expressions(dae, profile, "none", settings.pressure_breathing)])
    U = np.array(fu.map(t_col.size)(t_col))
    E0 = U[[dae.index("u", "gz"), dae.index("u", "pbg")], :]
    active = np.ones(t_col.size, dtype=bool)
    if settings.from_s is not None:
        active &= t_col >= settings.from_s - 1e-12
    if settings.above_g is not None:
        active &= E0[0] > settings.above_g
    tr = collocate(stage, t0, t_end, N, p_default=dae.p_values, x0_default=np.asarray(dae.x_rest),
                   e_default=None if g_as_decision else E0, c_max=settings.max_kPa,
                   rate_max_per_s=settings.rate_limit_kPa_per_s, objective=settings.objective,
                   smoothness=settings.smoothness, elastic=elastic, e_as_decision=g_as_decision,
                   e_bounds=g_bounds, threshold=settings.min_mmHg, active=active,
                   elastic_effort_weight=elastic_effort_weight, t_grid=t_grid,
                   shooting=settings.transcription == "multiple-shooting",
                   parallelization=parallelization)
    tr.dae, tr.profile, tr.settings, tr.groups = dae, profile, settings, groups
    tr.info["J_ref"] = tr.J_ref
    return tr


def linear_solver() -> str:
    """The IPOPT linear solver to use: HSL ma57 when its library loads, else MUMPS.

    Returns
    -------
    str
        ``"ma57"`` when ``libhsl`` or ``libcoinhsl`` (.so or .dylib) loads, else
        ``"mumps"``.
    """
    import ctypes

    for lib in ("libhsl.so", "libcoinhsl.so", "libhsl.dylib", "libcoinhsl.dylib"):
        try:
            ctypes.CDLL(lib)
        except OSError:
            continue
        return "ma57"
    return "mumps"


def make_solver(tr: Transcription, verbose: bool = False, warm_start: bool = False,
                linear: str | None = None, progress=None, options: dict | None = None,
                derivatives: str | None = None) -> ca.Function:
    """IPOPT (exact Hessian; MUMPS unless HSL is installed) on the parametric NLP.

    With ``warm_start`` IPOPT starts from the given primal AND dual point
    (``warm_start_init_point``) with small bound pushes: re-solves after a parameter or
    profile change. ``options`` (nlpsol options, e.g. ``{"expand": True}``) override
    the defaults; a speed hook for the benchmarks.

    Parameters
    ----------
    tr : Transcription
        The NLP; its ``settings`` give ``tol`` and ``max_iter`` (1e-8 and 1000 without).
    verbose : bool
        IPOPT's log (print level 5) when there is no ``progress`` callback; also prints
        the compiler command of "compiled" derivatives.
    warm_start : bool
        Start from the given primal and dual point (see above).
    linear : str, optional
        IPOPT linear solver (default :func:`linear_solver`).
    progress : casadi.Callback, optional
        nlpsol ``iteration_callback`` (e.g. :class:`antig.ocp.progress.IterationPrinter`);
        it replaces IPOPT's log.
    options : dict, optional
        nlpsol options overriding the defaults and the derivative options.
    derivatives : {"auto", "structured", "compiled", "automatic"}, optional
        How IPOPT gets the derivatives (:meth:`Transcription.derivative_options`); default
        ``tr.settings.derivatives`` ("auto" without settings).

    Returns
    -------
    casadi.Function
        The ``nlpsol`` solver: (x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0) ->
        (x, f, g, lam_x, lam_g, lam_p), in the scaled NLP of ``tr``.

    Raises
    ------
    ValueError
        For an unknown ``derivatives`` mode (:meth:`Transcription.derivative_options`).
    """
    opts = {
        "ipopt.linear_solver": linear or linear_solver(),
        "ipopt.hessian_approximation": "exact",
        "ipopt.tol": tr.settings.tol if tr.settings else 1e-8,
        "ipopt.max_iter": int(tr.settings.max_iter) if tr.settings else 1000,
        # a progress callback replaces IPOPT's own (developer-oriented) log
        "ipopt.print_level": 5 if verbose and progress is None else 0,
        "ipopt.sb": "yes",
        "ipopt.mu_strategy": "adaptive",
        # the collocation Jacobian is numerically rank-deficient at times (blood-volume
        # invariant); regularising it from the start avoids ~15 wasted factorisations
        # per iteration of IPOPT's inertia correction
        "ipopt.perturb_always_cd": "yes",
        # METIS nested dissection: ~10 % less MUMPS time per iteration than its automatic
        # choice on this banded KKT (ror-7g at 100 and 300 intervals; benchmarks/README.md)
        "ipopt.mumps_pivot_order": 5,
        # no MUMPS scaling: the NLP is scaled by construction (states, constraints and
        # commands are O(1)), and MUMPS's automatic scaling, recomputed at every
        # factorisation, took ~45 % of IPOPT's own time on ror-7g (per iteration 0.26 ->
        # 0.16 s at 100 intervals, 1.05 -> 0.58 s at 300; benchmarks/README.md)
        "ipopt.mumps_scaling": 0,
        "print_time": False,
    }
    if tr.info.get("shooting"):
        # the shooting NLP's functions hold a Newton solve per interval; their derivatives
        # (implicit-function theorem at the computed root) carry its error, and on ror-7g
        # the dual infeasibility stalls at 2e-5 .. 4e-5 once the primal is at 1e-11: accept
        # the iterate after 15 iterations below 1e-4 (IPOPT's "acceptable" termination; the
        # optimum agrees with the collocation one, tests/test_ocp.py)
        opts.update({"ipopt.acceptable_tol": SHOOTING_ACCEPTABLE_TOL, "ipopt.acceptable_iter": 15})
    if warm_start:
        opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-6,
                     "ipopt.warm_start_mult_bound_push": 1e-6, "ipopt.mu_init": 1e-4})
    if progress is not None:
        opts["iteration_callback"] = progress
    mode = derivatives or (tr.settings.derivatives if tr.settings else "auto")
    opts.update(tr.derivative_options(mode, verbose))
    opts.update(options or {})
    return ca.nlpsol("solver", "ipopt", tr.nlp, opts)
