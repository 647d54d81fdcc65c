"""The structured (and compiled) NLP derivatives of antig.ocp.derivatives against CasADi's
automatic differentiation of the same NLP graph.

Both are exact derivatives of the same function, so they agree to rounding: the structured
path sums the same products in a different order (chain rule through the point inputs
instead of through the MX graph). Entries reach ~1e11 at the test point (the wall laws'
exponentials far from rest), so agreement is checked relative to the largest entry:
1e-10 of it, ~1e6 ulps of the largest entry's magnitude -- far below any modelling error, far
above rounding noise. A test point far from the optimum (random, O(1) scaled values)
exercises every nonlinear term.
"""

import shutil
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import scipy.sparse as sp

from antig.model.dae import build_dae
from antig.ocp.settings import load_optimization_problem
from antig.ocp.design import build_transcription
from antig.ocp.blas import blas_single_thread
from antig.ocp.ipopt import make_solver

REL_TOL = 1e-10
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def setup():
    # not causal: these check derivatives (a causal grid adds a knot and bounds the commands)
    op = load_optimization_problem("ror-7g", 5, overrides={"suit.causal": False})
    dae = build_dae(op.problem.model, "beat-averaged")
    t0, t_end = float(op.problem.profile.knots[0][0]), float(op.problem.t_end_s)
    return op, dae, t0, t_end


def _point(tr, seed=0):
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.6, 1.4, tr.n_w)
    w = np.minimum(np.maximum(w, np.where(np.isfinite(tr.lbx), tr.lbx, -np.inf)), tr.ubx)
    return w, tr.p_default.copy(), rng.normal(size=tr.n_g)


def _automatic(tr, w, P, lam_f, lam_g):
    x, p = tr.nlp["x"], tr.nlp["p"]
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", tr.n_g)
    L = lf * tr.nlp["f"] + ca.dot(lg, tr.nlp["g"])
    F = ca.Function("auto", [x, p, lf, lg], [tr.nlp["g"], ca.jacobian(tr.nlp["g"], x), ca.triu(ca.hessian(L, x)[0]),
                                            ca.gradient(tr.nlp["f"], x)])
    g, J, H, gf = F(w, P, lam_f, lam_g)
    return np.array(g).ravel(), sp.csc_matrix(J.sparse()), sp.csc_matrix(H.sparse()), np.array(gf).ravel()


def _compare(tr, mode="structured"):
    w, P, lam_g = _point(tr)
    lam_f = 0.7
    g_a, J_a, H_a, gf_a = _automatic(tr, w, P, lam_f, lam_g)
    o = tr.derivative_options(mode)
    g_s, J_s = o["jac_g"](w, P)
    H_s = o["hess_lag"](w, P, lam_f, lam_g)
    _, gf_s = o["grad_f"](w, P)
    J_s, H_s = sp.csc_matrix(J_s.sparse()), sp.csc_matrix(H_s.sparse())
    assert np.max(np.abs(np.array(g_s).ravel() - g_a)) <= REL_TOL * np.max(np.abs(g_a))
    assert abs(J_s - J_a).max() <= REL_TOL * abs(J_a).max()
    assert abs(H_s - H_a).max() <= REL_TOL * abs(H_a).max()
    assert np.max(np.abs(np.array(gf_s).ravel() - gf_a)) <= REL_TOL * max(np.max(np.abs(gf_a)), 1.0)
    # the Hessian pattern is an upper triangle (IPOPT's convention via CasADi)
    assert sp.tril(H_s, -1).nnz == 0


@pytest.mark.parametrize("variant", [
    {},
    {"elastic": True},
    {"objective": "peak"},
    {"objective": "effort-l1"},
    {"bladders": "separate"},
    {"g_as_decision": True},
])
def test_structured_equals_automatic(setup, variant):
    from dataclasses import replace

    op, dae, t0, t_end = setup
    st = op.settings
    kw = {}
    for k in ("objective", "bladders"):
        if k in variant:
            st = replace(st, **{k: variant[k]})
    for k in ("elastic", "g_as_decision"):
        if k in variant:
            kw[k] = variant[k]
    tr = build_transcription(dae, op.problem.profile, st, t0, t_end, **kw)
    _compare(tr)


@pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None, reason="no C compiler")
def test_compiled_equals_automatic_and_is_cached(setup, tmp_path, monkeypatch):
    from antig.ocp import derivatives

    monkeypatch.setenv("ANTIG_CACHE_DIR", str(tmp_path))
    op, dae, t0, t_end = setup
    tr = build_transcription(dae, op.problem.profile, op.settings, t0, t_end)
    _compare(tr, "compiled")
    libs = list(derivatives.cache_dir().glob("point_*.so"))
    assert len(libs) == 1
    # a second build of the same structure (new parameter values do not matter) reuses it
    stamp = libs[0].stat().st_mtime_ns
    tr2 = build_transcription(dae.with_parameters(**{"walls.arteries.A": 0.9 * dae.p_values[0] + 0.1}),
                              op.problem.profile, op.settings, t0, t_end)
    tr2.derivative_options("compiled")
    assert [p.stat().st_mtime_ns for p in derivatives.cache_dir().glob("point_*.so")] == [stamp]


def test_modes_reach_the_same_optimum(setup):
    """IPOPT with structured and with automatic derivatives: the same optimum to IPOPT's
    tolerance (1e-6 relative in the objective), both started next to it (1e-3 relative
    perturbation of an optimum found first). The NLP is nonconvex: from a remote start
    (the resting state held over the run) the two modes' rounding can already lead to
    different local optima (0.095 and 0.123 with the head circulation), so the check is
    local, where wrong derivatives would still move the solve away."""
    op, dae, t0, t_end = setup
    tr = build_transcription(dae, op.problem.profile, op.settings, t0, t_end)
    lbg, ubg = tr.signal_bounds(op.settings.min_mmHg - 30.0, tr.active_mask())
    n_c = tr.ix_u.shape[0]
    start = tr.initial_guess(lambda t: dae.x_rest, lambda t: dae.z_rest, lambda t: np.zeros(n_c))
    S0 = make_solver(tr, derivatives="automatic")
    with blas_single_thread():
        w_star = np.asarray(S0(x0=start, p=tr.p_default, lbx=tr.lbx, ubx=tr.ubx, lbg=lbg, ubg=ubg)["x"]).ravel()
    assert S0.stats()["success"], S0.stats()["return_status"]
    rng = np.random.default_rng(0)
    x0 = np.clip(w_star * (1 + 1e-3 * rng.standard_normal(w_star.size)), tr.lbx, tr.ubx)
    sols = {}
    for mode in ("structured", "automatic"):
        S = make_solver(tr, derivatives=mode)
        with blas_single_thread():  # as antig's own IPOPT calls (more threads: another path)
            sol = S(x0=x0, p=tr.p_default, lbx=tr.lbx, ubx=tr.ubx, lbg=lbg, ubg=ubg)
        assert S.stats()["success"], (mode, S.stats()["return_status"])
        sols[mode] = float(sol["f"])
    assert sols["structured"] == pytest.approx(sols["automatic"], rel=1e-6)


def test_unknown_mode_is_a_clear_error(setup):
    op, dae, t0, t_end = setup
    tr = build_transcription(dae, op.problem.profile, op.settings, t0, t_end)
    with pytest.raises(ValueError, match="unknown derivatives 'fast'"):
        tr.derivative_options("fast")


def test_problem_file_selects_the_mode():
    from antig.problem import ProblemFileError

    op = load_optimization_problem("ror-7g", 5, overrides={"solver.derivatives": "compiled"})
    assert op.settings.derivatives == "compiled"
    assert load_optimization_problem("ror-7g", 5).settings.derivatives == "auto"
    with pytest.raises(ProblemFileError, match="derivatives"):
        load_optimization_problem("ror-7g", 5, overrides={"solver.derivatives": "fast"})


def test_structured_equals_automatic_pulsatile():
    """The pulsatile fidelity (45 states, no algebraic variables) through the same code."""
    op = load_optimization_problem(ROOT / "benchmarks" / "problems" / "ror-5g-pulsatile.toml", 4)
    assert op.problem.fidelity == "pulsatile"
    dae = build_dae(op.problem.model, "pulsatile")
    t0, t_end = float(op.problem.profile.knots[0][0]), float(op.problem.t_end_s)
    with pytest.warns(RuntimeWarning, match="per beat"):  # 4 intervals over ~49 beats
        tr = build_transcription(dae, op.problem.profile, op.settings, t0, t_end)
    # on the phase clock: the model's states, time, effort and one beats state per segment
    # (from_s = 8 s cuts the horizon in two)
    assert tr.clock == "phase" and tr.ix_z.shape[2] == 0 and tr.ix_x.shape[2] == len(dae.x_names) + 2 + 2
    _compare(tr)


def test_pulsatile_maneuver_is_rejected():
    from antig.problem import ProblemFileError

    with pytest.raises(ProblemFileError, match="maneuver-limit problems use 'beat-averaged'"):
        load_optimization_problem("max-plateau", overrides={"fidelity": "pulsatile"})


def test_auto_compiles_only_when_it_pays(setup, tmp_path, monkeypatch):
    """"auto": structured below COMPILE_FROM_INTERVALS with nothing cached; compiled from
    that size on, or at any size once the library is cached; structured without a compiler."""
    from antig.ocp import derivatives
    from antig.ocp import nlp as transcription

    monkeypatch.setenv("ANTIG_CACHE_DIR", str(tmp_path))
    op, dae, t0, t_end = setup
    tr = build_transcription(dae, op.problem.profile, op.settings, t0, t_end)

    def auto():  # the NLP decides once (its functions are built once): ask afresh
        tr.info.pop("auto_derivatives", None)
        return tr.resolved_derivatives("auto")

    assert tr.N < transcription.COMPILE_FROM_INTERVALS
    assert tr.resolved_derivatives("auto") == "structured"
    assert tr.resolved_derivatives("structured") == "structured"
    # the size rule, without building a 200-interval NLP: lower the threshold to this N
    monkeypatch.setattr(transcription, "COMPILE_FROM_INTERVALS", tr.N)
    assert auto() == "compiled"
    monkeypatch.setattr(transcription, "COMPILE_FROM_INTERVALS", tr.N + 1)
    assert auto() == "structured"
    if derivatives.c_compiler() is not None:
        tr.derivative_options("compiled")  # compiles into the (empty) cache
        assert list(derivatives.cache_dir().glob("point_*.so"))
        assert auto() == "compiled"
    monkeypatch.setattr(transcription, "c_compiler", lambda: None)
    assert auto() == "structured"
    with pytest.raises(ValueError, match="unknown derivatives 'fast'"):
        tr.resolved_derivatives("fast")


@pytest.mark.skipif(shutil.which("false") is None, reason="no 'false' command to stand in for a broken compiler")
def test_auto_falls_back_to_structured_when_the_compiler_fails(setup, tmp_path, monkeypatch):
    """"auto" picks compiling only for speed: a compiler that fails (here ``CC=false``)
    gives a warning and structured derivatives, not a failed solve; an explicit
    "compiled" still raises."""
    import subprocess

    from antig.ocp import nlp as transcription

    monkeypatch.setenv("ANTIG_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "false")
    monkeypatch.setattr(transcription, "COMPILE_FROM_INTERVALS", 1)
    op, dae, t0, t_end = setup
    tr = build_transcription(dae, op.problem.profile, op.settings, t0, t_end)
    assert tr.resolved_derivatives("auto") == "compiled"
    with pytest.warns(RuntimeWarning, match="using structured derivatives"):
        opts = tr.derivative_options("auto")
    assert set(opts) == {"grad_f", "jac_g", "hess_lag"}
    assert tr.resolved_derivatives("auto") == "structured"  # recorded for result.json
    tr2 = build_transcription(dae, op.problem.profile, op.settings, t0, t_end)
    with pytest.raises(subprocess.CalledProcessError):
        tr2.derivative_options("compiled")


def _toy_point_functions():
    """Tiny point functions with the names and signatures of point_functions' (fast to compile)."""
    from antig.ocp.derivatives import PointFunctions

    v, t, h, e, p, mu = (ca.SX.sym(n, k) for n, k in (("v", 3), ("t", 1), ("h", 1), ("e", 0), ("p", 1), ("mu", 2)))
    r = ca.vertcat(ca.sin(v[0]) * p, v[1] * v[2] + t * h)
    jac = ca.jacobian(r, v)
    hess = ca.hessian(ca.dot(mu, r), v)[0]
    return PointFunctions(ca.Function("point_r", [v, t, h, e, p], [r]),
                          ca.Function("point_jac", [v, t, h, e, p], [ca.vertcat(*jac.nonzeros())]),
                          ca.Function("point_hess", [v, mu, t, h, e, p], [ca.vertcat(*hess.nonzeros())]),
                          jac.sparsity(), hess.sparsity(), 3, 2)


@pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None, reason="no C compiler")
def test_background_compile_is_waited_for_not_repeated(tmp_path, monkeypatch):
    """compile_in_background starts one job per library; compiled() waits for it and loads
    the library (equal to the SX functions to rounding), leaving no build directory;
    a cached library starts no job."""
    from antig.ocp import derivatives

    monkeypatch.setenv("ANTIG_CACHE_DIR", str(tmp_path))
    pf = _toy_point_functions()
    job = derivatives.compile_in_background(pf)
    assert job is not None and derivatives.compile_in_background(pf) is job  # in flight: the same job
    cf = derivatives.compiled(pf)
    args = [np.array([0.3, -1.2, 2.0]), 0.7, 0.1, np.zeros(0), 1.5]
    for a, b in ((pf.r(*args), cf.r(*args)), (pf.jac(*args), cf.jac(*args)),
                 (pf.hess(args[0], [0.4, -2.0], *args[1:]), cf.hess(args[0], [0.4, -2.0], *args[1:]))):
        np.testing.assert_allclose(np.array(b), np.array(a), rtol=1e-14, atol=1e-14)
    assert len(list(derivatives.cache_dir().glob("point_*.so"))) == 1
    assert not list(derivatives.cache_dir().glob("build-*"))
    assert derivatives.compile_in_background(pf) is None
    assert not derivatives._JOBS


@pytest.mark.skipif(shutil.which("false") is None, reason="no 'false' command to stand in for a broken compiler")
def test_failed_or_abandoned_compile_leaves_nothing(tmp_path, monkeypatch):
    """A compiler that fails raises from wait(); a job dropped before wait() kills gcc;
    neither leaves a library or a build directory in the cache."""
    import subprocess

    from antig.ocp import derivatives

    monkeypatch.setenv("ANTIG_CACHE_DIR", str(tmp_path))
    pf = _toy_point_functions()
    monkeypatch.setenv("CC", "false")
    with pytest.raises(subprocess.CalledProcessError):
        derivatives.compiled(pf)
    assert not derivatives._JOBS
    monkeypatch.delenv("CC")
    if derivatives.c_compiler() is not None:
        job = derivatives.CompileJob(pf)
        procs = [p for _, p in job._procs]
        del job
        assert all(p.poll() is not None for p in procs)
    assert not list(derivatives.cache_dir().iterdir())


@pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None, reason="no C compiler")
def test_mesh_sequence_compiles_while_its_coarse_levels_solve(tmp_path, monkeypatch):
    """A sequenced problem whose derivatives compile starts gcc in its constructor and
    builds its IPOPT Function only when its own level is solved: the coarse level (below
    the compile threshold) solves on CasADi's virtual machine meanwhile. The fine level
    then runs compiled, and the deferred build counts in build_time_s. (That compiled and
    structured derivatives reach the same optimum: test_modes_reach_the_same_optimum and
    the comparisons above.)"""
    from antig.ocp import derivatives
    from antig.ocp import nlp as transcription
    from antig.ocp.design import ProtectionOCP

    monkeypatch.setenv("ANTIG_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(transcription, "COMPILE_FROM_INTERVALS", 80)
    op = load_optimization_problem("ror-7g", 80)
    ocp = ProtectionOCP(op)
    assert ocp.sequenced and ocp._deferred_build and not ocp._solvers
    assert len(derivatives._JOBS) == 1  # gcc is running
    built = ocp.build_s
    r = ocp.solve()
    assert r.status == "optimal" and r.solver["derivatives"] == "compiled"
    assert r.solver["build_time_s"] > built and not derivatives._JOBS
    assert len(list(derivatives.cache_dir().glob("point_*.so"))) == 1
