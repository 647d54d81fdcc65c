"""What a user without antig's transcription would write for ``ror-7g``.

:func:`opti_solve` is a plain CasADi ``Opti`` formulation of the same collocation problem,
written the straightforward way with IPOPT's default options; :func:`scipy_slsqp` is single
shooting as a scipy user would write it (``solve_ivp`` and SLSQP with finite-difference
gradients), stopped at a time cap with the best schedule it found. Both are described in
``benchmarks/README.md`` (section ``solve``, "baselines").
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

from antig import units
from antig.simulate import input_expressions

__all__ = ["opti_solve", "scipy_slsqp"]


def _causal_held(prob, st, dae, t_knots) -> np.ndarray:
    """The knots held at the ready pressure by the causal condition (antig.ocp.causal: the
    problem's definition, on this baseline's own grid)."""
    from antig.ocp.causal import held_knots

    return held_knots(prob.profile, t_knots, st.causal_opening_g(dae.spec.suit))


def _fixed_inputs(dae, prob, st):
    """u(t) with the suit commands zero, as a CasADi Function of t."""
    return ca.Function("u_fixed", [dae.t], [input_expressions(dae, prob.profile, "none", st.pressure_breathing)])


def opti_solve(dae, prob, st, t0, t_end, N, x_of_t, z_of_t, u_of_t, cpu_cap_s: float | None = None) -> dict:
    """Solve the problem with a naive ``Opti`` collocation; returns times and the schedule.

    ``cpu_cap_s``: IPOPT's ``max_cpu_time`` (none by default)."""
    if st.bladders != "shared":
        raise ValueError("the Opti baseline is written for one shared schedule")
    tb = time.perf_counter()
    cb = time.process_time()
    d = 3
    tau = ca.collocation_points(d, "radau")
    C, D, B = (np.array(m) for m in ca.collocation_coeff(tau))
    tau = np.concatenate([[0.0], tau])
    h = (t_end - t0) / N
    nx, nz = dae.x.numel(), dae.z.numel()
    xs, zs = np.asarray(dae.x_nominal, float), np.asarray(dae.z_nominal, float)
    f = ca.Function("f", [dae.t, dae.x, dae.z, dae.u, dae.p], [dae.ode, dae.alg, dae.outputs[st.signal]])
    uf = _fixed_inputs(dae, prob, st)
    i_cmd = [dae.index("u", f"suit_cmd_{b}") for b in dae.spec.suit.bladders]
    kpa_to_mmhg = units.convert(1.0, "kPa", "mmHg")
    vol = np.array([n.startswith("V_") for n in dae.x_names])
    pv = dae.p_values

    opti = ca.Opti()
    U = opti.variable(N + 1)  # command / 10 kPa at the interval ends
    opti.subject_to(opti.bounded(0, U, st.max_kPa / 10.0))
    if st.causal:  # the same problem as antig's: no command while G is below the opening G
        held = _causal_held(prob, st, dae, t0 + h * np.arange(N + 1))
        if held.any():
            opti.subject_to(U[np.flatnonzero(held).tolist()] <= st.ready_kPa / 10.0)
    rmax = st.rate_limit_kPa_per_s * h
    opti.subject_to(opti.bounded(-1, (U[1:] - U[:-1]) * 10.0 / rmax, 1))
    Xk = opti.variable(nx)
    opti.subject_to(Xk == np.asarray(dae.x_rest) / xs)
    effort = 0
    n_var = N + 1 + nx
    for k in range(N):
        Xc = opti.variable(nx, d)
        Zc = opti.variable(nz, d)
        n_var += nx * d + nz * d
        tk = t0 + k * h
        opti.set_initial(Xk, x_of_t(tk) / xs)
        Zall = ca.horzcat(Xk, Xc)
        Xp = Zall @ C  # d/dtau of the interpolant at the collocation points (scaled)
        for j in range(d):
            t = tk + tau[j + 1] * h
            opti.set_initial(Xc[:, j], x_of_t(t) / xs)
            opti.set_initial(Zc[:, j], z_of_t(t) / zs)
            c_kpa = (U[k] + tau[j + 1] * (U[k + 1] - U[k])) * 10.0
            u = ca.MX(uf(t))
            for i in i_cmd:
                u[i] = c_kpa * kpa_to_mmhg
            ode, alg, sig = f(t, Xc[:, j] * xs, Zc[:, j] * zs, u, pv)
            opti.subject_to(h * ode / xs == Xp[:, j])
            opti.subject_to(alg / 10.0 == 0)
            active = (st.from_s is None or t >= st.from_s - 1e-12)
            if active and st.above_g is not None:
                active = float(uf(t)[dae.index("u", "gz")]) > st.above_g
            if active:
                opti.subject_to((sig - st.min_mmHg) / 10.0 >= 0)
            effort = effort + h * B[j] * c_kpa**2
        opti.subject_to(opti.bounded(1e-3, ca.vec(Xc[np.flatnonzero(vol).tolist(), :]), np.inf))
        X_next = opti.variable(nx)
        n_var += nx
        opti.subject_to(X_next == Zall @ D)
        Xk = X_next
    opti.set_initial(Xk, x_of_t(t_end) / xs)
    for i in range(N + 1):
        opti.set_initial(U[i], min(max(u_of_t(t0 + i * h), 0.0), st.max_kPa) / 10.0)
    du = (U[1:] - U[:-1]) * 10.0
    J_ref = st.max_kPa**2 * (t_end - t0)
    opti.minimize((effort + st.smoothness * ca.sumsqr(du) / h) / J_ref)
    ipopt_opts = {"tol": st.tol, "max_iter": int(st.max_iter), "print_level": 0, "sb": "yes"}
    if cpu_cap_s:
        ipopt_opts["max_cpu_time"] = float(cpu_cap_s)
    opti.solver("ipopt", {"print_time": False}, ipopt_opts)
    ts = time.perf_counter()
    cs = time.process_time()
    try:
        sol = opti.solve()
        stats = sol.stats()
        Uv = np.asarray(sol.value(U)).ravel()
        obj = float(sol.value(opti.f)) * J_ref
    except RuntimeError:  # not converged: Opti raises; the last iterate is in opti.debug
        stats = opti.stats()
        Uv = np.asarray(opti.debug.value(U)).ravel()
        obj = float(opti.debug.value(opti.f)) * J_ref
    te = time.perf_counter()
    ce = time.process_time()
    fe = {k[len("t_wall_"):]: v for k, v in stats.items() if k.startswith("t_wall_nlp") and v}
    # opti.solve() builds the nlpsol (derivatives, sparsity) inside the call: the part of
    # the call before IPOPT's first evaluation is reported as set-up
    ipopt_s = float(stats.get("t_wall_total", te - ts))
    return {"build_s": (ts - tb) + max(0.0, (te - ts) - ipopt_s), "solve_s": ipopt_s,
            "formulate_s": ts - tb, "solve_call_s": te - ts, "build_cpu_s": cs - cb, "solve_call_cpu_s": ce - cs,
            "iterations": int(stats.get("iter_count", -1)), "return_status": stats.get("return_status"),
            "success": bool(stats.get("success")), "objective_kPa2_s": obj,
            "function_eval_s": float(sum(fe.values())), "function_eval_by_kind_s": fe,
            "n_variables": int(opti.nx), "n_constraints": int(opti.ng),
            "t_knots": (t0 + h * np.arange(N + 1)).tolist(),
            "commands_kPa": {b: np.maximum(Uv * 10.0, 0.0).tolist() for b in dae.spec.suit.bladders}}


class _Cap(Exception):
    """The wall-time cap was reached."""


def scipy_slsqp(dae, prob, st, t0, t_end, M, cap_s, target=None, rtol=1e-8) -> dict:
    """SLSQP on piecewise-constant commands (M steps); stops after ``cap_s`` s of CPU time.

    ``target`` = {"effort_kPa2_s", "min_margin_mmHg"}: the antig solution. The run is
    "reached" at the first simulated schedule with an effort at most the target's (plus
    0.1 %) and a margin (on a 0.01-s grid of its own simulation) at least the target's.
    """
    # the cap and the times are CPU time of this process (time.process_time): on a shared
    # machine wall time measures the other processes as much as this one
    started = time.process_time()
    wall0 = time.perf_counter()
    deadline = started + cap_s
    if st.bladders != "shared":
        raise ValueError("the scipy baseline is written for one shared schedule")
    grid = np.linspace(t0, t_end, M + 1)
    dt = np.diff(grid)
    # functions (numerical CasADi callables, as the simulate benchmark's baseline)
    uf_sx = input_expressions(dae, prob.profile, "none", st.pressure_breathing)
    cmd = ca.SX.sym("cmd_mmHg")
    u_sx = ca.vertcat(*[cmd if n.startswith("suit_cmd_") else uf_sx[i] for i, n in enumerate(dae.u_names)])
    u_fun = ca.Function("u", [dae.t, cmd], [u_sx])
    f = dae.function()
    pv = ca.DM(dae.p_values)
    nx, nz = dae.x.numel(), dae.z.numel()
    t, c = ca.MX.sym("t"), ca.MX.sym("c")
    x, z, zg = ca.MX.sym("x", nx), ca.MX.sym("z", nz), ca.MX.sym("zg", nz)
    par = ca.vertcat(t, x, c)
    g = ca.Function("g", [z, par], [f(t, x, z, u_fun(t, c), pv)[1]])
    newton = ca.rootfinder("z_of_x", "newton", g, {"abstol": 1e-10, "abstolStep": 1e-12, "max_iter": 50,
                                                    "error_on_fail": True, "show_eval_warnings": False})
    zs = newton(zg, par)
    xdot = f(t, x, zs, u_fun(t, c), pv)[0]
    rhs_f = ca.Function("rhs", [t, x, zg, c], [xdot, zs])
    jac_f = ca.Function("rhs_jacobian", [t, x, zg, c], [ca.jacobian(xdot, x)])
    of = dae.output_function([st.signal])
    sig_f = ca.Function("signal", [t, x, z, c], [of(t, x, z, u_fun(t, c), pv)])
    kpa_to_mmhg = units.convert(1.0, "kPa", "mmHg")
    z0 = np.asarray(dae.z_rest, float)
    fine = np.round(np.arange(t0, t_end + 1e-9, 0.01), 10)
    act_fine = np.ones(fine.size, bool) if st.from_s is None else fine >= st.from_s - 1e-12
    act_grid = np.ones(grid.size, bool) if st.from_s is None else grid >= st.from_s - 1e-12
    if st.above_g is not None:
        gz = np.array(ca.Function("gz_of_t", [dae.t], [uf_sx[dae.index("u", "gz")]]).map(fine.size)(fine)).ravel()
        act_fine &= gz > st.above_g
        act_grid &= np.interp(grid, fine, gz) > st.above_g
    J_ref = st.max_kPa**2 * (t_end - t0)
    cache: dict[bytes, dict] = {}
    # every simulated schedule (iterates and finite-difference points alike: each is an
    # admissible schedule), and when the first one as good as the target was found
    history: list[dict] = []
    reached = {"t": None}
    counters = {"simulations": 0, "iterations": 0}

    def callback(xk):
        counters["iterations"] += 1

    def simulate_schedule(cv):
        key = np.asarray(cv, float).tobytes()
        if key in cache:
            return cache[key]
        state = {"z": z0.copy()}

        def zsolve(tt, xx, cm):
            try:
                return rhs_f(tt, xx, state["z"], cm)
            except RuntimeError:
                return rhs_f(tt, xx, z0, cm)

        xk = np.asarray(dae.x_rest, float)
        sig_fine = np.full(fine.size, np.nan)
        for i in range(M):
            cm = float(cv[i]) * kpa_to_mmhg

            def rhs(tt, xx):
                if time.process_time() > deadline:
                    raise _Cap()
                xd, zz = zsolve(tt, xx, cm)
                state["z"] = np.array(zz).ravel()
                return np.array(xd).ravel()

            def jac(tt, xx):
                return np.array(jac_f(tt, xx, state["z"], cm))
            sel = (fine >= grid[i] - 1e-12) & (fine < grid[i + 1] - 1e-12) if i < M - 1 else fine >= grid[i] - 1e-12
            te = fine[sel]
            # the fine-grid points of this step and its end (for the next step's start)
            t_ev = np.unique(np.append(te, grid[i + 1]))
            sol = solve_ivp(rhs, (grid[i], grid[i + 1]), xk, method="BDF", jac=jac, rtol=rtol, atol=rtol,
                            t_eval=t_ev)
            if sol.status != 0:
                raise RuntimeError(sol.message)
            for n, (tt, xx) in enumerate(zip(te, sol.y.T[:te.size])):
                zz = np.array(zsolve(tt, xx, cm)[1]).ravel()
                state["z"] = zz
                sig_fine[np.flatnonzero(sel)[n]] = float(sig_f(tt, xx, zz, cm))
            xk = sol.y[:, -1]
        counters["simulations"] += 1
        sig_grid = np.interp(grid, fine, sig_fine)
        r = {"effort": float(np.sum(np.asarray(cv) ** 2 * dt)),
             "con": (sig_grid[act_grid] - st.min_mmHg) / 10.0,
             "margin_fine": float(np.min(sig_fine[act_fine] - st.min_mmHg)) if act_fine.any() else np.inf}
        if len(cache) > 200:
            cache.clear()
        cache[key] = r
        el = time.process_time() - started
        history.append({"t_s": el, "effort_kPa2_s": r["effort"], "min_margin_mmHg": r["margin_fine"]})
        if target and reached["t"] is None and r["effort"] <= target["effort_kPa2_s"] * 1.001 \
                and r["margin_fine"] >= target["min_margin_mmHg"]:
            reached["t"] = el
            raise _Cap()
        return r

    # start: the standard G-valve command at the middle of each control step
    fstd = ca.Function("u_std", [dae.t], [input_expressions(dae, prob.profile, "standard", st.pressure_breathing)])
    i_cmd = dae.index("u", f"suit_cmd_{list(dae.spec.suit.bladders)[0]}")
    mid = 0.5 * (grid[:-1] + grid[1:])
    c0 = np.clip(np.array(fstd.map(M)(mid))[i_cmd] / kpa_to_mmhg, 0, st.max_kPa)
    bounds = [(0.0, st.max_kPa)] * M
    if st.causal:  # a piecewise-constant step that sees G below the opening G stays at ready
        g_open = st.causal_opening_g(dae.spec.suit)
        frac = np.linspace(0.0, 1.0, 33)
        below = [(prob.profile(grid[i] + frac * (grid[i + 1] - grid[i])) < g_open).any() for i in range(M)]
        bounds = [(0.0, st.ready_kPa) if below[i] else b for i, b in enumerate(bounds)]
        c0 = np.minimum(c0, [b[1] for b in bounds])
    setup_s = time.process_time() - started
    status = "converged"
    message = ""
    try:
        res = minimize(lambda cv: simulate_schedule(cv)["effort"] / J_ref, c0, method="SLSQP",
                       bounds=bounds,
                       constraints=[{"type": "ineq", "fun": lambda cv: simulate_schedule(cv)["con"]}],
                       callback=callback, options={"maxiter": 1000, "ftol": 1e-8})
        message = str(res.message)
        if not res.success:
            status = "failed"
        simulate_schedule(res.x)
    except _Cap:
        status = "reached" if reached["t"] is not None else "cap"
    cpu = time.process_time() - started
    wall = time.perf_counter() - wall0
    feas = [h for h in history if h["min_margin_mmHg"] >= (target["min_margin_mmHg"] if target else -0.5)]
    best = min(feas, key=lambda h: h["effort_kPa2_s"]) if feas else \
        (max(history, key=lambda h: h["min_margin_mmHg"]) if history else None)
    return {"status": status, "message": message, "cpu_s": cpu, "wall_s": wall, "setup_cpu_s": setup_s,
            "cap_cpu_s": cap_s,
            "reached": reached["t"] is not None, "time_to_target_s": reached["t"],
            "best": best, "best_is_feasible": bool(feas), "target": target,
            "simulations": counters["simulations"], "iterations": counters["iterations"],
            "controls": M, "history": history}
