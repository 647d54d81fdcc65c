"""Post-optimal sensitivities of an optimal suit schedule to model parameters.

:func:`optimal_sensitivity` solves the problem on the parametric collocation NLP, moves
its parameter vector along d P / d theta (model parameters and rest state) and returns,
per parameter, dJ*/dtheta (chain rule and envelope), du*(t)/dtheta per bladder, the
margin derivatives with the schedule re-optimised and with the nominal schedule fixed, and
the active-set diagnostics; :func:`check_by_resolves` repeats them by central differences
of warm-started re-solves. See ``docs/sensitivity.md``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ..ocp.settings import OptimizationProblem, is_optimisation, load_optimization_problem
from ..ocp.stage import U_SCALE_KPA
from .kkt import KKTSensitivity, ParametricNLPFunctions, nlp_sensitivity
from .model import ParametricModel, parametric_model
from .params import SensitivityError
from .simulation import min_sensitivity, simulation_sensitivity

__all__ = ["OptimalSensitivity", "optimal_sensitivity", "check_by_resolves", "sensitivity_parameters",
           "SENSITIVITY_TOL", "FD_REL_STEP"]

#: IPOPT tolerance of the solve the sensitivities are taken at: the multipliers and the
#: active set must be resolved well below the FD agreement asked for (1e-3)
SENSITIVITY_TOL = 1e-10
#: relative step of the re-solve finite differences: the truncation error of a central
#: difference is O(h^2) ~ 1e-6 relative, the noise of a 1e-10-tolerance re-solve
#: ~1e-10 / 1e-3 = 1e-7, both far below the 1e-3 agreement asked for
FD_REL_STEP = 1e-3


@dataclass
class OptimalSensitivity:
    """Sensitivities of one optimal schedule (see the module notes).

    Attributes
    ----------
    names, units : list of str
        theta (full names) and the unit of each.
    theta : numpy.ndarray
        Nominal parameter values.
    objective : float
        J* (kPa^2 s, the NLP objective unscaled).
    dJ, dJ_envelope, dJ_normalised : numpy.ndarray
        (k,) dJ*/dtheta (chain rule and envelope; kPa^2 s per parameter unit) and
        (theta / J*) dJ*/dtheta (dimensionless).
    t_knots : numpy.ndarray
        Schedule knots, s.
    du : dict of str to numpy.ndarray
        Per bladder, (N+1, k) d u*/d theta at the knots, kPa per parameter unit.
    commands_kPa : dict of str to numpy.ndarray
        Per bladder, the optimal command at the knots, kPa.
    margin_colloc, d_margin_colloc : float, numpy.ndarray
        Min over the constrained collocation points of signal - threshold (mmHg), and its
        derivative with the schedule re-optimised.
    margin_fixed, d_margin_fixed : float, numpy.ndarray
        Re-simulated min margin of the nominal schedule and its derivative with that
        schedule kept fixed.
    kkt : KKTSensitivity
        The post-optimal sensitivity of the NLP (active set, checks).
    result : antig.ocp.result.OptimizationResult
        The solve the sensitivities are taken at.
    timing : dict
        solve_s (IPOPT), kkt_s (the post-optimal sensitivities), ratio, ...
    context : dict
        What :func:`check_by_resolves` needs to re-solve (the ProtectionOCP, the
        parametric model, the NLP parameter vector and bounds, directions, ...).
    check : dict or None
        Filled by :func:`check_by_resolves`.
    """

    names: list
    units: list
    theta: np.ndarray
    objective: float
    dJ: np.ndarray
    dJ_envelope: np.ndarray
    dJ_normalised: np.ndarray
    t_knots: np.ndarray
    du: dict
    commands_kPa: dict
    margin_colloc: float
    d_margin_colloc: np.ndarray
    margin_fixed: float
    d_margin_fixed: np.ndarray
    kkt: KKTSensitivity
    result: object
    timing: dict
    context: dict = field(default_factory=dict)
    check: dict | None = None


def sensitivity_parameters(op: OptimizationProblem, params=None) -> tuple[list | str, str]:
    """The requested parameter names and where they came from (argument or problem file).

    Parameters
    ----------
    op : OptimizationProblem
        The problem (its file's ``[sensitivity]`` section is read when ``params`` is None).
    params : str or list of str, optional
        Names given on the command line (``--params``).

    Returns
    -------
    names : list of str or str
        The requested names (unresolved; short names allowed).
    where : str
        ``"--params"`` or the file and key, for error messages.

    Raises
    ------
    SensitivityError
        If ``params`` is None and the file has no ``[sensitivity] parameters`` list, or
        the section has other keys or a value that is not a list of names.
    """
    if params is not None:
        return params, "--params"
    names = op.sensitivity_parameters
    if names is None:
        raise SensitivityError(f"{op.problem.file}: no parameters: give --params or [sensitivity] parameters = [...]")
    return list(names), f"{op.problem.file}: [sensitivity] key 'parameters'"


def _setup(problem, params, intervals, verbose):
    op = problem if is_optimisation(problem) else load_optimization_problem(problem, intervals)
    if intervals is not None and op.settings.intervals != intervals:
        op = OptimizationProblem(op.problem, replace(op.settings, intervals=int(intervals)))
    if op.problem.fidelity != "beat-averaged":
        raise SensitivityError(f"{op.problem.file}: post-optimal sensitivities are implemented for the "
                               f"beat-averaged fidelity, not {op.problem.fidelity!r}")
    names, where = sensitivity_parameters(op, params)
    pm = parametric_model(op.problem.model, names, where)
    op = OptimizationProblem(op.problem, replace(op.settings, tol=min(op.settings.tol, SENSITIVITY_TOL)))
    from ..ocp.design import ProtectionOCP

    # solve on the DAE whose parameters include theta (and, as every DAE, the references)
    ocp = ProtectionOCP(op, verbose=verbose, dae=pm.dae)
    return op, pm, ocp


def _directions(tr, pm: ParametricModel) -> np.ndarray:
    """d P / d theta: model parameters and initial state move, exogenous samples do not."""
    D = np.zeros((tr.nlp["p"].numel(), len(pm.names)))
    model_names = [tr.p_names[i] for i in tr.ix_p_model]
    for r, nm in zip(tr.ix_p_model, model_names):
        D[r] = pm.dp_dtheta[pm.dae.index("p", nm)]
    D[np.asarray(tr.ix_p_x0)] = pm.dx0_dtheta
    return D


def _P_at(tr, P_nominal, pm, theta) -> np.ndarray:
    """The NLP parameter vector at other theta (rest state re-solved by Newton)."""
    pv, x0, _ = pm.at(theta)
    P = np.array(P_nominal, dtype=float).copy()
    for r in tr.ix_p_model:
        P[r] = pv[pm.dae.index("p", tr.p_names[r])]
    P[np.asarray(tr.ix_p_x0)] = x0
    return P


def optimal_sensitivity(problem, params=None, intervals: int | None = None, verbose: bool = False,
                        fixed_schedule_margin: bool = True) -> OptimalSensitivity:
    """Solve an optimisation problem and differentiate its optimum with respect to theta.

    Parameters
    ----------
    problem : str, Path or OptimizationProblem
    params : str or list of str, optional
        Parameter names (short names allowed); default the file's ``[sensitivity]
        parameters``.
    intervals : int, optional
        Collocation intervals (default the file's).
    verbose : bool
    fixed_schedule_margin : bool
        Also compute d(min margin)/dtheta of the nominal schedule by forward sensitivities
        of a re-simulation.

    Returns
    -------
    OptimalSensitivity

    Raises
    ------
    SensitivityError
        Unknown parameter names, a pulsatile problem, or no optimum to differentiate.
    """
    op, pm, ocp = _setup(problem, params, intervals, verbose)
    st, prob = op.settings, op.problem
    res = ocp.solve()
    if res.status != "optimal" or res.nlp_solution is None:
        raise SensitivityError(f"{prob.file}: the optimisation ended {res.status!r}: no optimum to differentiate")
    tr = res.transcription
    sol = res.nlp_solution
    P = np.asarray(sol["p"], dtype=float)
    active = tr.active_mask()
    # the bounds of the final solve (they hold the local back-off)
    lbg, ubg = np.asarray(sol["lbg"], dtype=float), np.asarray(sol["ubg"], dtype=float)
    D = _directions(tr, pm)
    t0 = time.perf_counter()
    funcs = ParametricNLPFunctions(tr.nlp)
    kkt = nlp_sensitivity(funcs, sol["w"], sol["lam_g"], sol["lam_x"], P, tr.lbx, tr.ubx, lbg, ubg, D)
    t_kkt = time.perf_counter() - t0
    J_ref = tr.J_ref
    J = float(sol["f"]) * J_ref
    dJ, dJ_env = kkt.dJ * J_ref, kkt.dJ_envelope * J_ref
    du, cmds = {}, {}
    for i, grp in enumerate(tr.groups):
        for b in grp:
            du[b] = kkt.dw[tr.ix_u[i]] * U_SCALE_KPA
            cmds[b] = np.asarray(sol["w"])[tr.ix_u[i]] * U_SCALE_KPA
    # margin on the collocation grid, schedule re-optimised: signal_fun(w, P)
    t1 = time.perf_counter()
    w_sym, p_sym = tr.nlp["x"], tr.nlp["p"]
    sig = tr.signal_fun(w_sym, p_sym)
    sig_d = ca.Function("sig_d", [w_sym, p_sym], [sig, ca.jacobian(sig, w_sym), ca.jacobian(sig, p_sym)])
    s_val, s_w, s_p = sig_d(sol["w"], P)
    s_val = np.array(s_val).ravel()
    ka = np.flatnonzero(active)
    kmin = ka[int(np.argmin(s_val[ka]))]
    margin_c = float(s_val[kmin] - st.min_mmHg)
    row_w = np.array(s_w[int(kmin), :]).ravel()
    row_p = np.array(s_p[int(kmin), :]).ravel()
    d_margin_c = row_w @ np.nan_to_num(kkt.dw) + row_p @ D
    d_margin_c[~kkt.valid] = np.nan
    t_margin = time.perf_counter() - t1
    margin_f, d_margin_f, t_fixed = res.min_margin_mmHg, np.full(len(pm.names), np.nan), 0.0
    if fixed_schedule_margin:
        t2 = time.perf_counter()
        ss = simulation_sensitivity(pm, prob.profile, suit=res.schedule, pressure_breathing=prob.pressure_breathing,
                                    outputs=(st.signal,), t_end=ocp.t_end, dt=0.01)
        mask_t = st.constraint.active(ss.t, ss.gz)
        y = np.where(mask_t, ss.outputs[st.signal], np.inf)
        ms = min_sensitivity(ss.t, y, ss.d_outputs[st.signal])
        margin_f, d_margin_f = ms["value"] - st.min_mmHg, ms["d"]
        t_fixed = time.perf_counter() - t2
    solve_s = float(res.solver.get("solve_time_s", np.nan))
    timing = {"solve_s": solve_s, "kkt_s": t_kkt, "kkt_build_s": funcs.build_s,
              "kkt_without_build_s": t_kkt - funcs.build_s,
              "kkt_factorise_s": kkt.diagnostics["time_factorise_s"],
              "kkt_checks_s": kkt.diagnostics.get("time_checks_s", 0.0),
              "ratio_kkt_to_solve": t_kkt / solve_s,
              "ratio_kkt_without_build_to_solve": (t_kkt - funcs.build_s) / solve_s,
              "collocation_margin_s": t_margin, "fixed_schedule_margin_s": t_fixed,
              "ocp_build_s": float(res.solver.get("build_time_s", np.nan))}
    with np.errstate(divide="ignore", invalid="ignore"):
        dJn = pm.theta / J * dJ_env
    return OptimalSensitivity(
        names=list(pm.names), units=list(pm.units), theta=pm.theta.copy(), objective=J, dJ=dJ,
        dJ_envelope=dJ_env, dJ_normalised=dJn, t_knots=np.asarray(tr.t_grid), du=du, commands_kPa=cmds,
        margin_colloc=margin_c, d_margin_colloc=d_margin_c, margin_fixed=float(margin_f),
        d_margin_fixed=np.asarray(d_margin_f), kkt=kkt, result=res, timing=timing,
        context={"ocp": ocp, "pm": pm, "P": P, "lbg": lbg, "ubg": ubg, "D": D, "active": active,
                 "kmin": int(kmin), "sig_d": sig_d, "settings": st, "problem": op},
    )


def _resolve(sens: OptimalSensitivity, theta) -> dict:
    """Warm-started re-solve of the final NLP at other theta; J, commands, margins."""
    c = sens.context
    ocp, pm, tr = c["ocp"], c["pm"], sens.result.transcription
    P = _P_at(tr, c["P"], pm, theta)
    sol = sens.result.nlp_solution
    S = ocp.solver_function(warm=True)
    out, stats, dt = ocp.call_solver(S, tr, P, c["lbg"], c["ubg"], sol["w"], sol["lam_g"], sol["lam_x"])
    w = out["w"]
    cmds = {}
    for i, grp in enumerate(tr.groups):
        for b in grp:
            cmds[b] = w[tr.ix_u[i]] * U_SCALE_KPA
    s_val = np.array(c["sig_d"](w, P)[0]).ravel()
    ka = np.flatnonzero(c["active"])
    return {"J": out["f"] * tr.J_ref, "commands": cmds, "status": stats.get("return_status"),
            "margin_colloc": float(s_val[ka].min() - c["settings"].min_mmHg), "solve_s": dt,
            "iterations": int(stats.get("iter_count", -1))}


def check_by_resolves(sens: OptimalSensitivity, rel_step: float = FD_REL_STEP, band: float | None = 0.1) -> dict:
    """Central differences of warm-started re-solves (and, optionally, the +/- band re-solves).

    Parameters
    ----------
    sens : OptimalSensitivity
    rel_step : float
        Relative step h: re-solves at theta_j (1 +/- h) (see FD_REL_STEP), reduced to a
        quarter of the step over which the active set is predicted to hold.
    band : float, optional
        Also re-solve at theta_j (1 +/- band) for the plot (None: skip).

    Returns
    -------
    dict
        Per parameter: FD dJ, relative errors of dJ (chain rule and envelope), of du (max
        over the schedule relative to max |du|) and of the collocation margin; statuses;
        and the band schedules. Also stored in ``sens.check``.
    """
    out = {}
    for j, name in enumerate(sens.names):
        h = rel_step * abs(sens.theta[j]) if sens.theta[j] != 0 else rel_step
        # stay well inside the step over which the active set is predicted to hold: a
        # difference across an active-set change measures a different derivative
        h_active = 0.25 * float(sens.kkt.valid_step[j])
        h = min(h, h_active) if h_active > 0 else h
        th_p, th_m = sens.theta.copy(), sens.theta.copy()
        th_p[j] += h
        th_m[j] -= h
        rp, rm = _resolve(sens, th_p), _resolve(sens, th_m)
        fd_J = (rp["J"] - rm["J"]) / (2 * h)
        fd_du = {b: (rp["commands"][b] - rm["commands"][b]) / (2 * h) for b in sens.du}
        scale_u = max(max(np.abs(fd_du[b]).max() for b in fd_du), 1e-300)
        err_u = max(np.abs(fd_du[b] - sens.du[b][:, j]).max() for b in fd_du) / scale_u
        fd_m = (rp["margin_colloc"] - rm["margin_colloc"]) / (2 * h)
        rec = {
            "step": h, "fd_dJ": fd_J,
            "rel_err_dJ": abs(sens.dJ[j] - fd_J) / max(abs(fd_J), 1e-300),
            "rel_err_dJ_envelope": abs(sens.dJ_envelope[j] - fd_J) / max(abs(fd_J), 1e-300),
            "rel_err_du": float(err_u), "max_abs_fd_du": float(scale_u),
            "fd_d_margin_colloc": fd_m, "abs_err_d_margin_colloc": abs(sens.d_margin_colloc[j] - fd_m),
            "statuses": [rp["status"], rm["status"]],
            "fd_du": {b: v.tolist() for b, v in fd_du.items()},
        }
        if band:
            bp, bm = sens.theta.copy(), sens.theta.copy()
            bp[j] *= 1 + band
            bm[j] *= 1 - band
            rbp, rbm = _resolve(sens, bp), _resolve(sens, bm)
            rec["band"] = {"plus": {"J": rbp["J"], "status": rbp["status"], "commands": {b: v.tolist() for b, v in rbp["commands"].items()}},
                           "minus": {"J": rbm["J"], "status": rbm["status"], "commands": {b: v.tolist() for b, v in rbm["commands"].items()}}}
        out[name] = rec
    sens.check = out
    return out
