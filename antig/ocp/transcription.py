"""Direct collocation of the beat-averaged circulation DAE for suit-schedule design.

Transcription (``build_transcription``):

* horizon [t0, t_end] cut into N equal intervals of length h;
* on every interval, Radau IIA collocation of degree 3 (``ca.collocation_points(3,
  "radau")``): the differential states x at the interval start and at the 3 collocation
  points, the algebraic variables z (V_ed, V_es) at the collocation points only; the ODE
  and the algebraic equations are enforced at the collocation points; continuity joins
  the end of an interval (its last Radau point) to the start of the next;
* the initial state is fixed to ``dae.x_rest`` (the 1-G resting state);
* G(t) and the pressure-breathing mask pressure pbg(t) are fixed functions of time,
  evaluated from :func:`antig.simulate.input_expressions` at the collocation times;
* the decisions are the suit COMMANDS (the bladder states implement the hardware delay
  and rate limit), one value per interval boundary, **piecewise linear** in time between
  them (N + 1 values per schedule); with ``bladders="shared"`` one schedule drives every
  bladder, with ``"separate"`` each bladder has its own;
* bounds 0 <= u <= u_max (kPa) and |u_{k+1} - u_k| <= rate * h;
* path constraint ``signal(t) >= threshold`` at every collocation point where it is
  active (t >= from_s and, optionally, G(t) > above_g), scaled by 10 mmHg; an elastic
  variant adds slacks s >= 0 (mmHg) and a peak slack S >= s;
* objective: effort = (1/n_bladders) sum_b integral u_b(t)^2 dt (kPa^2 s; the Radau
  quadrature is exact for the piecewise-quadratic integrand) plus
  smoothness * sum_k (u_{k+1} - u_k)^2 / h (= smoothness * integral (du/dt)^2); or,
  for kind "peak", the peak command plus 1e-3 of the effort.

Scaling: states by ``dae.x_nominal``, algebraic variables by ``dae.z_nominal``, commands
by 10 kPa, objective by u_max^2 (t_end - t0) so IPOPT sees O(1) numbers. Everything is
built with SX (exact Hessian of the Lagrangian by IPOPT with MUMPS).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import units
from ..model.dae import CirculationDAE
from ..profiles import GProfile
from ..simulate import input_expressions

__all__ = ["OCPSettings", "Transcription", "build_transcription", "effort_of", "U_SCALE_KPA",
           "CONSTRAINT_SCALE_MMHG"]

DEGREE = 3
#: command scaling (kPa per unit decision)
U_SCALE_KPA = 10.0
#: path-constraint scaling (mmHg per unit)
CONSTRAINT_SCALE_MMHG = 10.0


@dataclass
class OCPSettings:
    """What to optimise (units in the names; pressures of the command in kPa)."""

    signal: str = "p_eye"
    min_mmHg: float = 21.0
    from_s: float | None = None
    above_g: float | None = None
    objective: str = "effort"
    smoothness: float = 1e-3
    bladders: str = "shared"  # or "separate"
    max_kPa: float = 69.0
    rate_limit_kPa_per_s: float = 50.0
    pressure_breathing: bool = False
    intervals: int = 150
    tol: float = 1e-6
    max_iter: int = 1000


@dataclass
class Transcription:
    """The NLP of one problem and how to read its solution."""

    dae: CirculationDAE
    profile: GProfile
    settings: OCPSettings
    t0: float
    t_end: float
    N: int
    h: float
    groups: list[list[str]]
    t_grid: np.ndarray  # N + 1 control / interval boundary times
    t_colloc: np.ndarray  # N * d collocation times
    active: np.ndarray  # bool, N * d
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    elastic: bool
    # index arrays into the decision vector
    ix_x: np.ndarray  # (N, d+1, nx): x at interval start (j=0) and collocation points
    ix_z: np.ndarray  # (N, d, nz)
    ix_u: np.ndarray  # (n_groups, N+1)
    ix_s: np.ndarray | None  # (N*d,) slacks (elastic)
    ix_S: int | None
    ix_P: int | None  # peak epigraph variable (objective "peak")
    x_scale: np.ndarray
    z_scale: np.ndarray
    effort_fun: ca.Function  # w -> effort (kPa^2 s)
    signal_fun: ca.Function  # w -> signal at collocation points (mmHg)
    build_s: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def n_w(self) -> int:
        return int(self.lbx.size)

    def commands_kPa(self, w: np.ndarray) -> np.ndarray:
        """(n_groups, N+1) command values, kPa."""
        return np.asarray(w)[self.ix_u] * U_SCALE_KPA

    def initial_guess(self, x_of_t, z_of_t, u_of_t) -> np.ndarray:
        """Decision vector from trajectories: callables t -> x (nx,), z (nz,), u (n_groups,) kPa."""
        w = np.zeros(self.n_w)
        tau = np.concatenate([[0.0], ca.collocation_points(DEGREE, "radau")])
        for k in range(self.N):
            for j in range(DEGREE + 1):
                t = self.t_grid[k] + tau[j] * self.h
                w[self.ix_x[k, j]] = np.asarray(x_of_t(t)) / self.x_scale
                if j > 0:
                    w[self.ix_z[k, j - 1]] = np.asarray(z_of_t(t)) / self.z_scale
        for i in range(self.N + 1):
            w[self.ix_u[:, i]] = np.clip(np.asarray(u_of_t(self.t_grid[i])), 0, self.settings.max_kPa) / U_SCALE_KPA
        if self.ix_s is not None:
            sig = np.array(self.signal_fun(w)).ravel()
            s = np.maximum(self.settings.min_mmHg - sig, 0.0) * self.active
            w[self.ix_s] = s / CONSTRAINT_SCALE_MMHG
            w[self.ix_S] = s.max() / CONSTRAINT_SCALE_MMHG
        if self.ix_P is not None:
            w[self.ix_P] = w[self.ix_u].max()
        return np.clip(w, self.lbx, self.ubx)


def effort_of(t: np.ndarray, commands_kPa: np.ndarray) -> float:
    """Effort (kPa^2 s) of sampled commands: trapezoid of the bladder mean of u^2.

    ``commands_kPa`` is (n_bladders, n_t) (or (n_t,) for one schedule).
    """
    c = np.atleast_2d(np.asarray(commands_kPa, dtype=float))
    return float(np.trapezoid(np.mean(c**2, axis=0), t))


def build_transcription(dae: CirculationDAE, profile: GProfile, settings: OCPSettings,
                        t0: float, t_end: float, elastic: bool = False,
                        elastic_effort_weight: float = 1e-4, parallelization: str = "serial",
                        interval_hook=None) -> Transcription:
    """Build the collocation NLP (see the module notes).

    Parameters
    ----------
    dae : CirculationDAE
        Beat-averaged (it must have algebraic variables or none; both work).
    profile : GProfile
        G(t).
    settings : OCPSettings
    t0, t_end : float
        Horizon, s.
    elastic : bool
        Add slacks on the path constraint and minimise the peak violation (then its
        integral, then a tiny effort) instead of the objective.
    parallelization : str
        ``Function.map`` mode over the intervals: "serial" (default), "unroll", "thread"
        or "openmp" (a speed hook for the benchmarks).
    interval_hook : callable, optional
        ``interval_hook(F) -> Function`` replaces the per-interval SX function ``F``
        before it is mapped, e.g. by a compiled equivalent (a speed hook for the
        benchmarks; it must keep F's signature and values).

    Returns
    -------
    Transcription
    """
    started = time.perf_counter()
    if settings.signal not in dae.outputs:
        raise ValueError(f"unknown constraint signal {settings.signal!r}")
    bladders = list(dae.spec.suit.bladders)
    if not bladders:
        raise ValueError(f"model {dae.spec.name} has no suit bladders to optimise")
    groups = [bladders] if settings.bladders == "shared" else [[b] for b in bladders]
    ng = len(groups)
    N = int(settings.intervals)
    h = (t_end - t0) / N
    d = DEGREE
    tau = np.concatenate([[0.0], ca.collocation_points(d, "radau")])
    # Lagrange basis: C[r, j] = dl_r/dtau at tau_j, D[r] = l_r(1), B[j] quadrature weights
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

    nx, nz = dae.x.numel(), dae.z.numel()
    x_scale = np.asarray(dae.x_nominal, dtype=float).copy()
    z_scale = np.asarray(dae.z_nominal, dtype=float).copy() if nz else np.zeros(0)
    p_val = dae.p_values

    # fixed inputs (G, pbg; commands zero) at the collocation times
    t_grid = t0 + h * np.arange(N + 1)
    t_col = np.array([t_grid[k] + tau[j] * h for k in range(N) for j in range(1, d + 1)])
    u_fixed_fun = ca.Function("u_fixed", [dae.t], [input_expressions(dae, profile, "none", settings.pressure_breathing)])
    U_fixed = np.array(u_fixed_fun.map(t_col.size)(t_col))  # nu x (N d)
    i_cmd = {b: dae.index("u", f"suit_cmd_{b}") for b in bladders}
    gz_col = U_fixed[dae.index("u", "gz"), :]
    active = np.ones(t_col.size, dtype=bool)
    if settings.from_s is not None:
        active &= t_col >= settings.from_s - 1e-12
    if settings.above_g is not None:
        active &= gz_col > settings.above_g

    f = ca.Function("f", [dae.t, dae.x, dae.z, dae.u, dae.p],
                    [dae.ode, dae.alg, dae.outputs[settings.signal]])

    # decision vector layout
    nw = 0

    def take(n):
        nonlocal nw
        idx = np.arange(nw, nw + n)
        nw += n
        return idx

    ix_x = np.zeros((N, d + 1, nx), dtype=int)
    ix_z = np.zeros((N, d, nz), dtype=int)
    for k in range(N):
        for j in range(d + 1):
            ix_x[k, j] = take(nx)
        for j in range(d):
            ix_z[k, j] = take(nz)
    ix_u = take(ng * (N + 1)).reshape(ng, N + 1)
    ix_s = take(N * d) if elastic else None
    ix_S = int(take(1)[0]) if elastic else None
    ix_P = int(take(1)[0]) if (settings.objective == "peak" and not elastic) else None
    w_sym = ca.MX.sym("w", nw)

    class _W:  # index the MX decision vector with numpy index arrays
        def __getitem__(self, idx):
            return w_sym[[int(i) for i in np.atleast_1d(idx)]] if not isinstance(idx, (int, np.integer)) else w_sym[int(idx)]

    w = _W()
    lbx = np.full(nw, -np.inf)
    ubx = np.full(nw, np.inf)
    lbx[ix_u.ravel()] = 0.0
    ubx[ix_u.ravel()] = settings.max_kPa / U_SCALE_KPA
    # volumes stay positive
    vol = np.array([n.startswith("V_") for n in dae.x_names])
    for k in range(N):
        for j in range(d + 1):
            lbx[ix_x[k, j][vol]] = 1e-3
    lbx[ix_x[0, 0]] = ubx[ix_x[0, 0]] = np.asarray(dae.x_rest) / x_scale
    if elastic:
        lbx[ix_s] = 0.0
        lbx[ix_S] = 0.0
        ubx[ix_s[~active]] = 0.0
    if ix_P is not None:
        lbx[ix_P] = 0.0
        ubx[ix_P] = settings.max_kPa / U_SCALE_KPA

    # --- one interval as an SX function, mapped over the N intervals ----------------
    nu = U_fixed.shape[0]
    Xs = ca.SX.sym("X", nx, d + 1)  # scaled
    Zs = ca.SX.sym("Z", nz, d)
    ua = ca.SX.sym("ua", ng)  # scaled commands at the interval ends
    ub = ca.SX.sym("ub", ng)
    Uf = ca.SX.sym("Uf", nu, d)  # fixed inputs at the collocation points
    tc = ca.SX.sym("tc", d)
    Xk = [Xs[:, j] * x_scale for j in range(d + 1)]
    res, sigs, eff = [], [], 0
    for j in range(1, d + 1):
        u_g = [(ua[i] + tau[j] * (ub[i] - ua[i])) * U_SCALE_KPA for i in range(ng)]
        u_list = [Uf[m, j - 1] for m in range(nu)]
        for i, grp in enumerate(groups):
            for b in grp:
                u_list[i_cmd[b]] = units.convert(u_g[i], "kPa", "mmHg")
        zk = Zs[:, j - 1] * z_scale if nz else ca.SX(0, 1)
        ode, alg, sig = f(tc[j - 1], Xk[j], zk, ca.vertcat(*u_list), p_val)
        xp = sum(C[r, j] * Xk[r] for r in range(d + 1))
        res.append((h * ode - xp) / x_scale)
        if nz:
            res.append(alg / 10.0)  # mmHg residuals
        sigs.append(sig)
        eff = eff + h * B[j] * sum(len(grp) * ui**2 for ui, grp in zip(u_g, groups)) / len(bladders)
    x_end = sum(D[r] * Xk[r] for r in range(d + 1)) / x_scale
    F_int = ca.Function("interval", [Xs, Zs, ua, ub, Uf, tc],
                        [ca.vertcat(*res), x_end, ca.vertcat(*sigs), eff])
    if interval_hook is not None:
        F_int = interval_hook(F_int)
    F_map = F_int.map(N, parallelization)
    Xall = ca.horzcat(*[w[ix_x[k, j]] for k in range(N) for j in range(d + 1)])
    Zall = ca.horzcat(*[w[ix_z[k, j]] for k in range(N) for j in range(d)]) if nz else ca.MX(0, N * d)
    UA = ca.horzcat(*[w[ix_u[:, k]] for k in range(N)])
    UB = ca.horzcat(*[w[ix_u[:, k + 1]] for k in range(N)])
    UF = ca.DM(U_fixed)
    TC = ca.DM(t_col.reshape(N, d).T)
    R, XE, SIG, EFF = F_map(Xall, Zall, UA, UB, UF, TC)
    sig_all = ca.vec(SIG)  # collocation order
    effort = ca.sum2(EFF)
    g = [ca.vec(R)]
    lbg = [0.0] * (R.numel())
    ubg = [0.0] * (R.numel())
    if N > 1:
        nxt = ca.horzcat(*[w[ix_x[k + 1, 0]] for k in range(N - 1)])
        g.append(ca.vec(XE[:, :N - 1] - nxt))
        lbg += [0.0] * (nx * (N - 1))
        ubg += [0.0] * (nx * (N - 1))
    act = np.flatnonzero(active)
    if act.size:
        viol = sig_all[act.tolist()] - settings.min_mmHg
        if elastic:
            viol = viol + w[ix_s[act]] * CONSTRAINT_SCALE_MMHG
        g.append(viol / CONSTRAINT_SCALE_MMHG)
        lbg += [0.0] * act.size
        ubg += [np.inf] * act.size
    # rate limit on the command, linear
    du = ca.vertcat(*[w[ix_u[i, k + 1]] - w[ix_u[i, k]] for i in range(ng) for k in range(N)]) * U_SCALE_KPA
    rmax = settings.rate_limit_kPa_per_s * h
    g.append(du / (rmax if rmax > 0 else 1.0))
    lbg += [-1.0] * du.numel()
    ubg += [1.0] * du.numel()
    smooth = settings.smoothness * ca.sumsqr(du) / h / ng  # bladder-group mean, like the effort
    J_ref = settings.max_kPa**2 * (t_end - t0)
    if elastic:
        s = w[ix_s] * CONSTRAINT_SCALE_MMHG
        qw = np.tile(h * B[1:], N)
        s_int = ca.dot(ca.DM(qw), s)
        g.append(w[ix_S] - w[ix_s])
        lbg += [0.0] * (N * d)
        ubg += [np.inf] * (N * d)
        obj = w[ix_S] + 0.1 * s_int / CONSTRAINT_SCALE_MMHG / (t_end - t0) + elastic_effort_weight * (effort + smooth) / J_ref
    elif ix_P is not None:
        g.append(ca.repmat(w[ix_P], ng * (N + 1), 1) - w[ix_u.ravel()])
        lbg += [0.0] * (ng * (N + 1))
        ubg += [np.inf] * (ng * (N + 1))
        obj = w[ix_P] + 1e-3 * (effort + smooth) / J_ref
    else:
        obj = (effort + smooth) / J_ref
    sig_expr = [sig_all]
    nlp = {"x": w_sym, "f": obj, "g": ca.vertcat(*g)}
    effort_fun = ca.Function("effort", [w_sym], [effort])
    signal_fun = ca.Function("signal", [w_sym], [ca.vertcat(*sig_expr)])
    tr = Transcription(
        dae=dae, profile=profile, settings=settings, t0=t0, t_end=t_end, N=N, h=h, groups=groups,
        t_grid=t_grid, t_colloc=t_col, active=active, nlp=nlp, lbx=lbx, ubx=ubx,
        lbg=np.array(lbg), ubg=np.array(ubg), elastic=elastic, ix_x=ix_x, ix_z=ix_z, ix_u=ix_u,
        ix_s=ix_s, ix_S=ix_S, ix_P=ix_P, x_scale=x_scale, z_scale=z_scale,
        effort_fun=effort_fun, signal_fun=signal_fun,
    )
    tr.info["J_ref"] = J_ref
    tr.build_s = time.perf_counter() - started
    return tr


def make_solver(tr: Transcription, verbose: bool = False, options: dict | None = None) -> ca.Function:
    """IPOPT (MUMPS, exact Hessian) on the transcription.

    ``options`` (nlpsol options, e.g. ``{"expand": True, "ipopt.hessian_approximation":
    "limited-memory"}``) override the defaults below; a speed hook for the benchmarks.
    """
    opts = {
        "ipopt.linear_solver": "mumps",
        "ipopt.hessian_approximation": "exact",
        "ipopt.tol": tr.settings.tol,
        "ipopt.max_iter": int(tr.settings.max_iter),
        "ipopt.print_level": 5 if verbose else 0,
        "ipopt.sb": "yes",
        "ipopt.mu_strategy": "adaptive",
        # the collocation Jacobian is numerically rank-deficient at times (blood-volume
        # invariant); regularising it from the start avoids ~15 wasted factorisations
        # per iteration of IPOPT's inertia correction
        "ipopt.perturb_always_cd": "yes",
        "print_time": False,
    }
    opts.update(options or {})
    return ca.nlpsol("solver", "ipopt", tr.nlp, opts)
