"""``antig solve``: the least-effort suit schedule that keeps a head-level pressure up.

:func:`load_optimization_problem` reads a problem file with the optimisation sections
(``[constraint]``, ``[objective]``, ``[solver]`` and the ``[suit]`` keys ``schedule =
"optimize"``, ``bladders``, ``max_kPa``/``max_psi``, ``rate_limit_kPa_per_s``/
``rate_limit_psi_per_s``), validates them strictly and hands the rest to
:func:`antig.problem.load_problem`. :func:`solve_problem` transcribes (see
:mod:`antig.ocp.transcription`), solves with IPOPT, re-simulates the optimal schedule
with :func:`antig.simulate.simulate` (dt 0.01 s) and measures the margin there; when the
problem is infeasible it solves the elastic problem and reports the smallest achievable
peak violation and when it occurs.

Effort of a schedule (optimum and baselines alike): the bladder mean of the integral of
the squared command, kPa^2 s, trapezoid on the 0.01-s re-simulation grid.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import units
from ..datasets import read_toml
from ..model.dae import build_dae
from ..problem import Problem, ProblemFileError, load_problem, problem_path
from ..profiles import GProfile
from ..simulate import SimulationResult, SuitSchedule, simulate
from .transcription import OCPSettings, build_transcription, effort_of, make_solver

__all__ = ["OptimizationProblem", "OptimizationResult", "load_optimization_problem", "solve_problem",
           "SIGNALS", "schedule_from_knots"]

SIGNALS = ("p_eye", "p_eye_sys", "p_arch", "p_brain")
_CONSTRAINT_KEYS = {"signal", "min_mmHg", "from_s", "above_g"}
_OBJECTIVE_KEYS = {"kind", "smoothness"}
_SOLVER_KEYS = {"transcription", "intervals", "fidelity", "tol", "max_iter"}
_SUIT_OPT_KEYS = {"bladders", "max_kPa", "max_psi", "rate_limit_kPa_per_s", "rate_limit_psi_per_s"}
#: re-simulated margin below which a "solved" schedule counts as violating, mmHg
MARGIN_TOL_MMHG = 0.5
#: re-simulation step, s
RESIM_DT_S = 0.01
_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_INFEASIBLE = ("Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility",
               "Not_Enough_Degrees_Of_Freedom")


@dataclass(frozen=True)
class OptimizationProblem:
    """A simulation problem plus what to optimise."""

    problem: Problem
    settings: OCPSettings


@dataclass
class OptimizationResult:
    """Outcome of :func:`solve_problem` (pressures of commands in kPa)."""

    status: str  # "optimal" | "infeasible" | "solver-failure"
    problem: OptimizationProblem
    t_knots: np.ndarray
    commands_kPa: dict[str, np.ndarray]  # per model bladder, at t_knots
    schedule: SuitSchedule
    resim: SimulationResult
    objective: float  # NLP objective value, unscaled: effort + smoothness term, kPa^2 s
    effort_kPa2_s: float
    min_margin_mmHg: float
    t_min_margin_s: float
    baselines: dict[str, dict]
    baseline_results: dict[str, SimulationResult]
    solver: dict
    violation: dict | None = None
    messages: list[str] = field(default_factory=list)


def _fail(path, where, msg):
    raise ProblemFileError(f"{path}: {where}: {msg}")


def _num(path, where, v, lo=-math.inf, hi=math.inf, integer=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(path, where, f"expected a number, got {v!r}")
    if integer and (not isinstance(v, int)):
        _fail(path, where, f"expected an integer, got {v!r}")
    if not lo <= v <= hi:
        _fail(path, where, f"value {v} out of range [{lo}, {hi}]")
    return int(v) if integer else float(v)


def _unknown(path, section, table, known):
    if not isinstance(table, dict):
        _fail(path, section, "expected a table")
    extra = sorted(set(table) - known)
    if extra:
        _fail(path, section, f"unknown key(s) {', '.join(map(repr, extra))}; known keys: {', '.join(sorted(known))}")


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} to TOML")


def dump_toml(data: dict) -> str:
    """A minimal TOML writer for problem files (scalars, lists, one level of tables)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def simulation_part(path: Path, raw: dict) -> dict:
    """The problem without the optimisation sections, paths made absolute, suit 'none'."""
    sim = {k: v for k, v in raw.items() if k not in ("constraint", "objective", "solver")}
    sim["suit"] = {k: v for k, v in dict(raw.get("suit", {})).items() if k not in _SUIT_OPT_KEYS}
    sim["suit"]["schedule"] = "none"
    model = sim.get("model")
    if isinstance(model, str) and (model.endswith(".toml") or len(Path(model).parts) > 1):
        if not Path(model).is_absolute():
            sim["model"] = str((path.parent / model).resolve())
    prof = dict(sim.get("profile", {})) if isinstance(sim.get("profile"), dict) else sim.get("profile")
    if isinstance(prof, dict) and isinstance(prof.get("file"), str) and not Path(prof["file"]).is_absolute():
        prof["file"] = str((path.parent / prof["file"]).resolve())
        sim["profile"] = prof
    return sim


def load_optimization_problem(path_or_name, intervals: int | None = None) -> OptimizationProblem:
    """Read a problem file with optimisation sections (see the module notes).

    Raises
    ------
    ProblemFileError
        Unknown keys or bad values, naming the file and the key.
    """
    path = problem_path(path_or_name)
    raw = read_toml(path, ProblemFileError)
    suit = raw.get("suit", {})
    _unknown(path, "[suit]", suit, _SUIT_OPT_KEYS | {"schedule", "pressure_breathing"})
    if suit.get("schedule") != "optimize":
        _fail(path, "[suit] key 'schedule'", f"expected \"optimize\" for antig solve, got {suit.get('schedule')!r}")
    con = raw.get("constraint")
    if con is None:
        _fail(path, "[constraint]", "missing section")
    _unknown(path, "[constraint]", con, _CONSTRAINT_KEYS)
    obj = raw.get("objective", {})
    _unknown(path, "[objective]", obj, _OBJECTIVE_KEYS)
    sol = raw.get("solver", {})
    _unknown(path, "[solver]", sol, _SOLVER_KEYS)

    st = OCPSettings()
    sig = con.get("signal", "p_eye")
    if sig not in SIGNALS:
        _fail(path, "[constraint] key 'signal'", f"{sig!r} is not one of {', '.join(SIGNALS)}")
    st.signal = sig
    if "min_mmHg" not in con:
        _fail(path, "[constraint] key 'min_mmHg'", "missing")
    st.min_mmHg = _num(path, "[constraint] key 'min_mmHg'", con["min_mmHg"], -500, 500)
    if "from_s" in con:
        st.from_s = _num(path, "[constraint] key 'from_s'", con["from_s"], 0, 3600)
    if "above_g" in con:
        st.above_g = _num(path, "[constraint] key 'above_g'", con["above_g"], -20, 20)
    kind = obj.get("kind", "effort")
    if kind not in ("effort", "peak"):
        _fail(path, "[objective] key 'kind'", f"{kind!r} is not 'effort' or 'peak'")
    st.objective = kind
    st.smoothness = _num(path, "[objective] key 'smoothness'", obj.get("smoothness", 1e-3), 0, 1e6)
    bl = suit.get("bladders", "shared")
    if bl not in ("shared", "separate"):
        _fail(path, "[suit] key 'bladders'", f"{bl!r} is not 'shared' or 'separate'")
    st.bladders = bl
    for base, unit_kpa, unit_psi, default in (("max", "kPa", "psi", 69.0),
                                              ("rate_limit", "kPa_per_s", "psi_per_s", 50.0)):
        k1, k2 = f"{base}_{unit_kpa}", f"{base}_{unit_psi}"
        if k1 in suit and k2 in suit:
            _fail(path, f"[suit] key {k2!r}", f"give {k1!r} or {k2!r}, not both")
        if k2 in suit:
            val = units.convert(_num(path, f"[suit] key {k2!r}", suit[k2], 0, 1e4), "psi", "kPa")
        else:
            val = _num(path, f"[suit] key {k1!r}", suit.get(k1, default), 0, 1e4)
        setattr(st, "max_kPa" if base == "max" else "rate_limit_kPa_per_s", float(val))
    tr = sol.get("transcription", "collocation")
    if tr != "collocation":
        _fail(path, "[solver] key 'transcription'", f"{tr!r}: only 'collocation' (Radau, degree 3) is implemented")
    st.intervals = _num(path, "[solver] key 'intervals'", sol.get("intervals", 150), 2, 5000, integer=True)
    if intervals is not None:
        st.intervals = int(intervals)
    st.tol = _num(path, "[solver] key 'tol'", sol.get("tol", 1e-6), 1e-14, 1.0)
    st.max_iter = _num(path, "[solver] key 'max_iter'", sol.get("max_iter", 1000), 1, 100000, integer=True)
    fid = sol.get("fidelity", raw.get("fidelity", "beat-averaged"))
    if fid != "beat-averaged":
        _fail(path, "[solver] key 'fidelity'", f"{fid!r}: only 'beat-averaged' is implemented for optimisation")
    pbg = suit.get("pressure_breathing", False)
    st.pressure_breathing = bool(pbg) if isinstance(pbg, bool) else pbg

    sim = simulation_part(path, raw)
    sim["fidelity"] = fid
    fd, tmp = tempfile.mkstemp(suffix=".toml", prefix="antig-solve-")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(dump_toml(sim))
        try:
            prob = load_problem(tmp)
        except ProblemFileError as exc:
            raise ProblemFileError(str(exc).replace(tmp, str(path))) from None
    finally:
        os.unlink(tmp)
    prob = replace(prob, file=path, raw=raw)
    st.pressure_breathing = prob.pressure_breathing
    return OptimizationProblem(prob, st)


def schedule_from_knots(t: np.ndarray, commands_kPa: dict[str, np.ndarray], source: str = "optimised") -> SuitSchedule:
    """The SuitSchedule that :func:`antig.simulate.read_suit_csv` builds from these rows."""
    return SuitSchedule({b: GProfile(t, units.convert(np.maximum(np.asarray(v), 0.0), "kPa", "mmHg"),
                                     smooth_s=0.025, label=f"suit {b}")
                         for b, v in commands_kPa.items()}, source)


def _commands_from_inputs(dae, profile, suit, pbg, t) -> np.ndarray:
    import casadi as ca

    from ..simulate import input_expressions

    fu = ca.Function("u", [dae.t], [input_expressions(dae, profile, suit, pbg)])
    U = np.array(fu.map(len(t))(t))
    rows = [dae.index("u", f"suit_cmd_{b}") for b in dae.spec.suit.bladders]
    return units.convert(U[rows, :], "mmHg", "kPa")


def margin(res: SimulationResult, st: OCPSettings) -> tuple[float, float]:
    """min over the active times of signal - threshold (mmHg) and when, from a simulation."""
    act = np.ones(res.t.size, dtype=bool)
    if st.from_s is not None:
        act &= res.t >= st.from_s - 1e-12
    if st.above_g is not None:
        act &= res["gz"] > st.above_g
    if not act.any():
        return math.inf, float("nan")
    m = res[st.signal] - st.min_mmHg
    k = np.flatnonzero(act)[int(np.argmin(m[act]))]
    return float(m[k]), float(res.t[k])


def solve_problem(path_or_problem, intervals: int | None = None, verbose: bool = False) -> OptimizationResult:
    """Solve an optimisation problem file (or a loaded :class:`OptimizationProblem`).

    Parameters
    ----------
    path_or_problem : str, Path or OptimizationProblem
        A problem file with ``[suit] schedule = "optimize"``, a bundled problem name
        (``"ror-7g-optimize"``) or a loaded problem.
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
    say = print if verbose else (lambda *a, **k: None)
    op = path_or_problem if isinstance(path_or_problem, OptimizationProblem) else \
        load_optimization_problem(path_or_problem, intervals)
    if intervals is not None and op.settings.intervals != intervals:
        op = OptimizationProblem(op.problem, replace(op.settings, intervals=int(intervals)))
    prob, st = op.problem, op.settings
    t_all = time.perf_counter()
    dae = build_dae(prob.model, "beat-averaged")
    t0 = float(prob.profile.knots[0][0])
    t_end = float(prob.t_end_s)
    say(f"antig solve: {prob.name}: {st.signal} >= {st.min_mmHg} mmHg, {st.bladders} bladders, "
        f"{st.intervals} intervals, t {t0}-{t_end} s")
    # baselines (and the initial guess from the standard valve)
    base_res, baselines = {}, {}
    for name in ("none", "standard"):
        r = simulate(dae, prob.profile, suit=name, pressure_breathing=prob.pressure_breathing,
                     t_end=t_end, dt=RESIM_DT_S)
        c = _commands_from_inputs(dae, prob.profile, name, prob.pressure_breathing, r.t)
        m, tm = margin(r, st)
        eff = effort_of(r.t, c)
        du = np.diff(c, axis=1) / np.diff(r.t)
        smooth = st.smoothness * float(np.mean(np.sum(du**2 * np.diff(r.t), axis=1)))
        base_res[name] = r
        baselines[name] = {"objective": eff + smooth, "effort_kPa2_s": eff,
                           "min_margin_mmHg": m, "t_min_margin_s": tm}
        say(f"  baseline {name}: effort {eff:.1f} kPa^2 s, min margin {m:.2f} mmHg at {tm:.2f} s")
    std = base_res["standard"]

    def interp(arr):
        return lambda t: np.array([np.interp(t, std.t, arr[:, i]) for i in range(arr.shape[1])])

    tb = time.perf_counter()
    tr = build_transcription(dae, prob.profile, st, t0, t_end)
    S = make_solver(tr, verbose)
    build_s = time.perf_counter() - tb
    c_std = _commands_from_inputs(dae, prob.profile, "standard", prob.pressure_breathing, std.t)
    bl = list(dae.spec.suit.bladders)

    def u_guess(t):
        return [np.interp(t, std.t, c_std[bl.index(g[0])]) for g in tr.groups]
    w0 = tr.initial_guess(interp(std.x), interp(std.z), u_guess)
    say(f"  NLP: {tr.n_w} variables, {tr.lbg.size} constraints, built in {build_s:.2f} s; solving...")
    ts = time.perf_counter()
    sol = S(x0=w0, lbx=tr.lbx, ubx=tr.ubx, lbg=tr.lbg, ubg=tr.ubg)
    stats = S.stats()
    solve_s = time.perf_counter() - ts
    rstat = stats.get("return_status", "?")
    solver = {"return_status": rstat, "success": bool(stats.get("success", False)),
              "iterations": int(stats.get("iter_count", -1)), "build_s": build_s, "solve_s": solve_s,
              "intervals": st.intervals, "variables": tr.n_w, "constraints": int(tr.lbg.size)}
    say(f"  IPOPT: {rstat} after {solver['iterations']} iterations in {solve_s:.1f} s")
    w = np.array(sol["x"]).ravel()
    J_ref = tr.info["J_ref"]
    objective = float(sol["f"]) * J_ref

    def realise(wv, trn):
        U = trn.commands_kPa(wv)
        cmds = {}
        for i, grp in enumerate(trn.groups):
            for b in grp:
                cmds[b] = np.maximum(U[i], 0.0)
        sched = schedule_from_knots(trn.t_grid, cmds)
        r = simulate(dae, prob.profile, suit=sched, pressure_breathing=prob.pressure_breathing,
                     t_end=t_end, dt=RESIM_DT_S)
        return cmds, sched, r

    status = "optimal" if rstat in _OK else ("infeasible" if rstat in _INFEASIBLE else "solver-failure")
    cmds, sched, resim = realise(w, tr)
    m, tm = margin(resim, st)
    say(f"  re-simulated: min margin {m:.2f} mmHg at {tm:.2f} s")
    # discretisation error between the collocation grid and the re-simulation: back the
    # threshold off by the measured shortfall and re-solve (warm start), at most 3 times
    backoff = 0.0
    for _ in range(3):
        if status != "optimal" or m >= -MARGIN_TOL_MMHG:
            break
        backoff += -m + 0.1
        tr = build_transcription(dae, prob.profile, replace(st, min_mmHg=st.min_mmHg + backoff), t0, t_end)
        S = make_solver(tr, verbose)
        sol = S(x0=w, lbx=tr.lbx, ubx=tr.ubx, lbg=tr.lbg, ubg=tr.ubg)
        stb = S.stats()
        solver["iterations"] += int(stb.get("iter_count", 0))
        solver["return_status"] = stb.get("return_status", "?")
        if stb.get("return_status") not in _OK:
            break
        w = np.array(sol["x"]).ravel()
        objective = float(sol["f"]) * tr.info["J_ref"]
        cmds, sched, resim = realise(w, tr)
        m, tm = margin(resim, st)
        say(f"  back-off {backoff:.2f} mmHg: re-simulated min margin {m:.2f} mmHg at {tm:.2f} s")
    solver["backoff_mmHg"] = backoff
    solver["solve_s"] = time.perf_counter() - ts
    violation = None
    if status != "optimal":
        say("  elastic re-solve (slack on the path constraint)...")
        te = time.perf_counter()
        tre = build_transcription(dae, prob.profile, st, t0, t_end, elastic=True)
        Se = make_solver(tre, verbose)
        w0e = tre.initial_guess(interp(std.x), interp(std.z), u_guess)
        sole = Se(x0=w0e, lbx=tre.lbx, ubx=tre.ubx, lbg=tre.lbg, ubg=tre.ubg)
        se = Se.stats()
        we = np.array(sole["x"]).ravel()
        s = we[tre.ix_s] * 10.0
        k = int(np.argmax(s))
        solver["elastic"] = {"return_status": se.get("return_status"), "iterations": int(se.get("iter_count", -1)),
                             "solve_s": time.perf_counter() - te}
        max_s = float(s[k])
        if True:
            cmds, sched, resim = realise(we, tre)
            m, tm = margin(resim, st)
            violation = {"max_violation_mmHg": max_s, "t_max_violation_s": float(tre.t_colloc[k]),
                         "resim_min_margin_mmHg": m, "t_resim_min_margin_s": tm}
            status = "infeasible" if max_s > MARGIN_TOL_MMHG / 5 else status
            objective = float(tre.effort_fun(we))
            say(f"  smallest achievable violation {max_s:.2f} mmHg at {tre.t_colloc[k]:.2f} s")
    solver["total_s"] = time.perf_counter() - t_all
    t_r = resim.t
    eff = effort_of(t_r, np.vstack([np.interp(t_r, tr.t_grid, cmds[b]) for b in dae.spec.suit.bladders]))
    return OptimizationResult(
        status=status, problem=op, t_knots=tr.t_grid, commands_kPa=cmds, schedule=sched, resim=resim,
        objective=objective, effort_kPa2_s=eff, min_margin_mmHg=m, t_min_margin_s=tm,
        baselines=baselines, baseline_results=base_res, solver=solver, violation=violation,
    )
