"""The parametric NLP of one problem structure (:class:`Transcription`): its contract
(decisions, parameters, constraints and their index maps), bounds, derivative options,
initial guesses and how to read a solution (docs/optimisation.md#the-parametric-nlp)."""

from __future__ import annotations

import subprocess
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..model.dae import CirculationDAE
from ..model.variants import variant_dae
from ..profiles import GProfile
from ..simulate import input_expressions
from .derivatives import _to_casadi, c_compiler, compile_in_background, is_compiled
from .settings import DERIVATIVE_MODES, OCPSettings
from .stage import CONSTRAINT_SCALE_MMHG, U_SCALE_KPA, StageModel, radau_matrices

__all__ = ["Transcription", "COMPILE_FROM_INTERVALS"]

#: "auto" derivatives compile from this many intervals on (or load an already compiled
#: library at any size): below it a first solve spends more time in gcc than the compiled
#: functions save over a typical solve's iterations (docs/optimisation.md#derivatives)
COMPILE_FROM_INTERVALS = 200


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
        if st is None:
            return np.ones(self.t_colloc.size, dtype=bool)
        if st.above_g is not None and gz_colloc is None:
            gz_colloc = self.exogenous(self.profile)[0]
        return st.constraint.active(self.t_colloc, gz_colloc)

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
        initial state), ``reflex.p_set`` and the resting references are recomputed for the
        new values (:func:`antig.model.variants.variant_dae`, the one meaning of a
        parameter change; a set point or reference given is held).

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
