"""Sensitivities: parameter names, the KKT engine on toy NLPs with closed-form solutions,
the rest-state derivatives and the simulation sensitivities against finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.sparse as sp
import pytest

from antig.cli import main
from antig.model import load_model
from antig.profiles import gradual_onset, rapid_onset
from antig.sensitivity import (SensitivityError, crossing_sensitivity, min_sensitivity, nlp_sensitivity,
                               parameter_unit, parametric_model, resolve_parameters, simulation_sensitivity,
                               valid_parameter_names)
from antig.sensitivity import kkt as kkt_mod


@pytest.fixture(scope="module")
def spec():
    return load_model("reference-adult")


# --- parameter names ------------------------------------------------------------------
def test_short_names_expand_to_every_wall_group(spec):
    assert resolve_parameters("A,B", spec) == [
        "walls.arteries.A", "walls.leg_veins.A", "walls.veins.A", "walls.ventricle.A",
        "walls.arteries.B", "walls.leg_veins.B", "walls.veins.B", "walls.ventricle.B"]
    assert resolve_parameters(["walls.ventricle.B_systole", "levels.eye", "A"], spec)[:3] == [
        "walls.ventricle.B_systole", "levels.eye", "walls.arteries.A"]


def test_unknown_parameter_lists_valid_names(spec):
    with pytest.raises(SensitivityError) as exc:
        resolve_parameters("walls.arteries.C", spec, where="--params")
    msg = str(exc.value)
    assert "--params" in msg and "walls.arteries.C" in msg
    assert "walls.veins.B" in msg and "compartments.ven_thigh.suit_transmission" in msg
    with pytest.raises(SensitivityError):
        resolve_parameters("", spec)
    with pytest.raises(SensitivityError):  # derived, not selectable
        resolve_parameters("reflex.p_set", spec)


def test_parameter_units(spec):
    assert parameter_unit("walls.veins.B", spec) == "mmHg"
    assert parameter_unit("walls.veins.A", spec) == "1"
    assert parameter_unit("levels.eye", spec) == "cm"
    assert parameter_unit("reflex.effectors.hr.delay", spec) == "s"
    # the vagal path's times are seconds (a table by the names' last part said "1")
    assert parameter_unit("reflex.effectors.hr.vagal_delay", spec) == "s"
    assert parameter_unit("tissue_pressure_per_g.calf", spec) == "mmHg/G"
    # every parameter a sensitivity can be taken to has a unit from the model file
    assert all(parameter_unit(n, spec) for n in valid_parameter_names(spec))


def test_cli_unknown_parameter_exit_2(capsys, tmp_path):
    code = main(["sensitivity", "problems/ror-7g.toml", "--params", "A,Q", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert "unknown parameter 'Q'" in err and "walls.arteries.A" in err
    assert "Traceback" not in err


def test_cli_refuses_existing_directory(capsys, tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    code = main(["sensitivity", "problems/ror-7g.toml", "--params", "A", "--out", str(tmp_path)])
    assert code == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "x"


# --- the KKT engine on toy NLPs --------------------------------------------------------
def _toy():
    """min (w0 - p)^2 + (w1 - 2p)^2 + w2^2  s.t.  w0 + w1 <= 1,  w2 >= p (a moving bound).

    Closed form: w2 = p; if 3p > 1 the constraint is active, w = ((1-p)/2, (1+p)/2),
    J = (1 - 3p)^2 / 2 + p^2; otherwise w = (p, 2p), J = p^2; the switch is at p = 1/3.
    """
    w, p = ca.SX.sym("w", 3), ca.SX.sym("p")
    nlp = {"x": w, "p": p, "f": (w[0] - p) ** 2 + (w[1] - 2 * p) ** 2 + w[2] ** 2, "g": w[0] + w[1]}
    S = ca.nlpsol("toy", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-12,
                                       "ipopt.sb": "yes"})

    def solve(pv):
        lbx, ubx = [-10, -10, pv], [10, 10, 10]
        r = S(x0=0, p=pv, lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=1)
        s = nlp_sensitivity(nlp, r["x"], r["lam_g"], r["lam_x"], [pv], lbx, ubx, [-np.inf], [1],
                            dbounds={"x": np.array([[0.0], [0.0], [1.0]])})
        return np.array(r["x"]).ravel(), s

    return solve


@pytest.fixture(scope="module")
def toy():
    return _toy()


@pytest.mark.parametrize("pv", [0.5, 0.8])
def test_toy_active_constraint_closed_form(toy, pv):
    w, s = toy(pv)
    # the IPOPT solution at tol 1e-12 and the closed form differ by ~1e-8 (barrier
    # parameter), far inside the 1e-6 asked of the derivatives
    assert np.allclose(w, [(1 - pv) / 2, (1 + pv) / 2, pv], atol=1e-6)
    assert s.valid[0]
    assert np.allclose(s.dw[:, 0], [-0.5, 0.5, 1.0], atol=1e-6)
    dJ = -3 * (1 - 3 * pv) + 2 * pv
    assert s.dJ[0] == pytest.approx(dJ, rel=1e-6)
    assert s.dJ_envelope[0] == pytest.approx(dJ, rel=1e-6)
    # the active set holds until p = 1/3 (the multiplier reaches zero)
    assert s.valid_step[0] == pytest.approx(pv - 1 / 3, rel=1e-5)
    d = s.diagnostics
    assert d["licq"] and d["sosc"] and d["strongly_active_inequalities"] == 1
    assert d["strongly_active_bounds"] == 1
    assert d["reduced_hessian_min_eig"] == pytest.approx(2.0, rel=1e-6)  # 2 I on null(1, 1, .)


def test_toy_inactive_constraint_closed_form(toy):
    w, s = toy(0.2)
    assert s.valid[0]
    assert np.allclose(s.dw[:, 0], [1.0, 2.0, 1.0], atol=1e-6)
    assert s.dJ[0] == pytest.approx(0.4, rel=1e-6) and s.dJ_envelope[0] == pytest.approx(0.4, rel=1e-6)
    # the constraint becomes active at p = 1/3
    assert s.valid_step[0] == pytest.approx(1 / 3 - 0.2, rel=1e-5)


def test_toy_switching_constraint_is_flagged_not_differentiated(toy):
    """At p = 1/3 the constraint is weakly active: left and right derivatives differ."""
    _, s = toy(1 / 3)
    assert not s.valid[0]
    assert np.isnan(s.dw).all()
    assert "weakly active" in s.reasons[0][0]
    assert s.diagnostics["weakly_active_constraints"] == [0]
    # J* is still differentiable there (both branches give dJ = 2p): the envelope holds
    assert s.dJ_envelope[0] == pytest.approx(2 / 3, rel=1e-5)


def test_dependent_active_constraints_fail_licq():
    """Two copies of one active constraint: multipliers not unique, KKT singular."""
    w, p = ca.SX.sym("w", 2), ca.SX.sym("p")
    nlp = {"x": w, "p": p, "f": (w[0] - p) ** 2 + (w[1] - p) ** 2, "g": ca.vertcat(w[0] + w[1], 2 * w[0] + 2 * w[1])}
    S = ca.nlpsol("dup", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-12,
                                       "ipopt.sb": "yes"})
    r = S(x0=0, p=1.0, lbg=-np.inf, ubg=[1, 2])
    s = nlp_sensitivity(nlp, r["x"], r["lam_g"], r["lam_x"], [1.0], [-np.inf] * 2, [np.inf] * 2,
                        [-np.inf] * 2, [1, 2])
    assert not s.valid[0]
    assert s.diagnostics["licq"] is not True
    # the value function is still right from the multipliers: J = 2 (p - 1/2)^2, dJ = 2
    assert s.dJ_envelope[0] == pytest.approx(2.0, rel=1e-6)


def test_negative_curvature_fails_sosc():
    """A saddle point of the Lagrangian on the null space: w0 w1 on w0 = w1 ... maximum, not minimum."""
    w, p = ca.SX.sym("w", 2), ca.SX.sym("p")
    # at w = (p, -p) with the constraint w0 + w1 = 0 the objective -(w0 - w1)^2/4 + p w0 is
    # stationary; its reduced Hessian along (1, -1) is -2: not a minimum
    nlp = {"x": w, "p": p, "f": -((w[0] - w[1]) ** 2) / 4 + p * (w[0] - w[1]), "g": w[0] + w[1]}
    wv = np.array([1.0, -1.0])  # stationary: d/dw0 = -(w0-w1)/2 + p = 0 with p = 1
    s = nlp_sensitivity(nlp, wv, [0.0], [0.0, 0.0], [1.0], [-np.inf] * 2, [np.inf] * 2, [0.0], [0.0])
    assert s.diagnostics["sosc"] is False
    assert s.diagnostics["reduced_hessian_min_eig"] == pytest.approx(-1.0, rel=1e-9)


def test_large_problem_checks_agree_with_dense(toy, monkeypatch):
    """The Lanczos (large-problem) LICQ / SOSC checks give the dense numbers on the toy."""
    monkeypatch.setattr(kkt_mod, "DENSE_LIMIT", 0)
    _, s = toy(0.5)
    d = s.diagnostics
    assert "Lanczos" in d["method"]
    assert d["licq"] and d["sosc"]
    assert d["sosc_inertia"]["ok"]
    assert d["reduced_hessian_min_eig"] == pytest.approx(2.0, rel=1e-5)
    assert d["licq_sigma_min"] == pytest.approx(np.sqrt(2.0), rel=1e-5)  # A = (1, 1) on the free vars


def test_large_problem_checks_flag_dependent_constraints(monkeypatch):
    """The large-problem LICQ check (refined augmented solves) catches duplicated constraints."""
    monkeypatch.setattr(kkt_mod, "DENSE_LIMIT", 0)
    w, p = ca.SX.sym("w", 2), ca.SX.sym("p")
    nlp = {"x": w, "p": p, "f": (w[0] - p) ** 2 + (w[1] - p) ** 2, "g": ca.vertcat(w[0] + w[1], 2 * w[0] + 2 * w[1])}
    wv, lam = np.array([0.5, 0.5]), np.array([0.5, 0.25])  # stationary at p = 1 (one of many multipliers)
    s = nlp_sensitivity(nlp, wv, lam, [0.0, 0.0], [1.0], [-np.inf] * 2, [np.inf] * 2, [-np.inf] * 2, [1, 2])
    assert s.diagnostics["licq"] is False
    assert not s.valid[0] and np.isnan(s.dw).all()
    assert any("LICQ" in r for r in s.reasons[0])


def test_large_problem_checks_flag_negative_curvature(monkeypatch):
    """The large-problem SOSC check (inertia of the regularised LDL') catches a saddle."""
    monkeypatch.setattr(kkt_mod, "DENSE_LIMIT", 0)
    w, p = ca.SX.sym("w", 2), ca.SX.sym("p")
    nlp = {"x": w, "p": p, "f": -((w[0] - w[1]) ** 2) / 4 + p * (w[0] - w[1]), "g": w[0] + w[1]}
    s = nlp_sensitivity(nlp, np.array([1.0, -1.0]), [0.0], [0.0, 0.0], [1.0], [-np.inf] * 2, [np.inf] * 2,
                        [0.0], [0.0])
    d = s.diagnostics
    assert d["sosc"] is False and not d["sosc_inertia"]["ok"]
    assert d["reduced_hessian_most_negative_eig"] == pytest.approx(-1.0, rel=1e-6)
    assert not s.valid[0]


@pytest.mark.parametrize("shift, minimum", [(3.0, True), (-0.5, False)])
def test_regularised_kkt_solves_indefinite_saddle_systems(shift, minimum):
    """RegularisedKKT against a dense solve, and its inertia against dense eigenvalues.

    Random sparse H = M + M' + shift I - 5 A'A: indefinite (the -5 A'A part), and on
    null(A) positive definite for shift = 3 (a strict minimum: inertia (n, m)) but not for
    shift = -0.5. Refined solves must reach 1e-12 relative in both cases.
    """
    rng = np.random.default_rng(3)
    n, m = 60, 20
    A = sp.random(m, n, density=0.15, random_state=rng) + sp.eye(m, n)
    M = sp.random(n, n, density=0.05, random_state=rng)
    H = (M + M.T) + shift * sp.eye(n) - 5.0 * (A.T @ A)
    Z = scipy.linalg.null_space(A.toarray())
    assert (np.linalg.eigvalsh(Z.T @ H.toarray() @ Z).min() > 0) == minimum
    assert np.linalg.eigvalsh(H.toarray()).min() < 0
    K = np.block([[H.toarray(), A.toarray().T], [A.toarray(), np.zeros((m, m))]])
    ev = np.linalg.eigvalsh(K)
    b = rng.standard_normal((n + m, 3))
    R = kkt_mod.RegularisedKKT(H, A)
    x, x_ref = R.solve(b), np.linalg.solve(K, b)
    assert np.abs(x - x_ref).max() < 1e-10 * np.abs(x_ref).max()
    assert max(R.residuals) < 1e-12
    assert R.inertia == (int(np.sum(ev > 0)), int(np.sum(ev < 0)))
    assert R.inertia_ok == minimum


# --- rest state and simulation -----------------------------------------------------------
@pytest.fixture(scope="module")
def pm(spec):
    return parametric_model(spec, ["walls.veins.B", "compartments.ven_thigh.suit_transmission", "walls.arteries.A"])


def test_rest_state_derivative_matches_newton_resolves(pm):
    """d x_rest / d theta (IFT) against central differences of Newton re-solves.

    Step 1e-4 relative: the Newton residual tolerance 1e-10 gives noise ~1e-10 / 1e-4 =
    1e-6 relative, the O(h^2) truncation 1e-8; 1e-4 agreement asked.
    """
    for j in range(len(pm.names)):
        h = 1e-4 * abs(pm.theta[j])
        tp, tm = pm.theta.copy(), pm.theta.copy()
        tp[j] += h
        tm[j] -= h
        (pp, xp, _), (pmv, xm, _) = pm.at(tp), pm.at(tm)
        fd_x = (xp - xm) / (2 * h)
        fd_p = (pp - pmv) / (2 * h)
        scale = np.abs(fd_x).max()
        # absolute floor 1e-6 (mL, mmHg per unit): the suit transmission does not act at
        # rest, its exact derivative is 0 and the differences hold only Newton noise (~1e-8)
        assert np.abs(fd_x - pm.dx0_dtheta[:, j]).max() < 1e-4 * scale + 1e-6, pm.names[j]
        assert np.abs(fd_p - pm.dp_dtheta[:, j]).max() < 1e-4 * np.abs(fd_p).max() + 1e-6, pm.names[j]
    # the set point moves with the wall constants (it is the resting sensed pressure)
    assert abs(pm.dp_dtheta[pm.dae.index("p", "reflex.p_set"), 2]) > 0


@pytest.fixture(scope="module")
def sim_sens(pm):
    prof = rapid_onset(5.0, hold_s=3.0)
    kw = dict(t_end=9.0, dt=0.05, rtol=1e-10, atol=1e-10, outputs=("p_eye", "p_arch", "p_brain"))
    nominal = simulation_sensitivity(pm, prof, "standard", **kw)
    # central differences at two steps. 1e-3 relative: with tolerances 1e-10 the
    # re-simulation noise is ~1e-10 * 100 mmHg / (2e-3 theta), small enough for the
    # summaries (minimum and crossing, interpolated on the 0.05-s grid). 1e-4 for the
    # output trajectories: at 1e-3 the O(h^2) truncation reached 1.6 % of the derivative at
    # one sample (walls.veins.B, p_eye at 3.8 s, where the eye-level column passes the
    # corner of the neck waterfall); at 1e-4 it is 1.7e-4. 1e-3 agreement asked of both.
    fds = {}
    for rel in (1e-3, 1e-4):
        fds[rel] = []
        for j in range(len(pm.names)):
            h = rel * abs(pm.theta[j])
            tp, tm = pm.theta.copy(), pm.theta.copy()
            tp[j] += h
            tm[j] -= h
            fds[rel].append((h, simulation_sensitivity(pm, prof, "standard", theta=tp, **kw),
                             simulation_sensitivity(pm, prof, "standard", theta=tm, **kw)))
    return nominal, fds


def test_pulsatile_initial_state_derivative_matches_newton_resolves(spec):
    """The pulsatile start (mid-diastolic image of the rest state) moves with theta as the
    IFT says: central differences of Newton re-solves, step and tolerance as above."""
    pp = parametric_model(spec, ["walls.arteries.A", "walls.veins.B"], fidelity="pulsatile")
    assert pp.dae.fidelity == "pulsatile" and pp.dz0_dtheta.shape == (0, 2)
    assert pp.dx0_dtheta.shape == (len(pp.dae.x_names), 2)
    for j in range(2):
        h = 1e-4 * abs(pp.theta[j])
        tp, tm = pp.theta.copy(), pp.theta.copy()
        tp[j] += h
        tm[j] -= h
        fd = (pp.at(tp)[1] - pp.at(tm)[1]) / (2 * h)
        assert np.abs(fd - pp.dx0_dtheta[:, j]).max() < 1e-4 * np.abs(fd).max() + 1e-6, pp.names[j]
    with pytest.raises(ValueError, match="fidelity"):
        parametric_model(spec, "walls.veins.B", fidelity="beat-by-beat")


@pytest.mark.slow
def test_pulsatile_output_sensitivities_match_resimulations(spec):
    """Pulsatile d p_eye(t) / d theta (CVODES forward sensitivities through the 1-G
    warm-up and a 4-G onset) against central differences of simulate() re-runs.

    Step 1e-3 relative with re-simulations at tolerance 1e-12: at 1e-10 the beat-to-beat
    integration noise (~1e-10 of 100 mmHg, amplified by the valve events over 7 s of
    beats) over a 1e-4 step gave 5e-3 of the peak derivative, at 1e-12 it is ~1e-5
    (measured 8e-6 for arterial A); the O(h^2) truncation of a 1e-3 step is ~1e-6. The
    sensitivities themselves run at 1e-10. 1e-3 agreement asked, on every 5-ms sample.
    """
    from antig.simulate import simulate

    pp = parametric_model(spec, ["walls.arteries.A", "walls.veins.B"], fidelity="pulsatile")
    prof = rapid_onset(4.0, rate_g_per_s=2.0, hold_s=2.0)
    run = dict(t_end=5.0, dt=0.005, warmup_s=2.0)
    S = simulation_sensitivity(pp, prof, "standard", outputs=("p_eye",), rtol=1e-10, atol=1e-10, **run)
    for j in range(2):
        h = 1e-3 * abs(pp.theta[j])
        ys = []
        for sign in (1, -1):
            th = pp.theta.copy()
            th[j] += sign * h
            pv, x0, _ = pp.at(th)
            r = simulate(pp.dae, prof, suit="standard", p=pv, x0=x0, rtol=1e-12, atol=1e-12, **run)
            ys.append(np.asarray(r["p_eye"]))
        fd = (ys[0] - ys[1]) / (2 * h)
        ad = S.d_outputs["p_eye"][:, j]
        assert ad.shape == fd.shape == S.t.shape
        assert np.abs(fd - ad).max() < 1e-3 * np.abs(fd).max(), pp.names[j]
        assert np.abs(fd).max() > 1e-2  # both constants move eye-level pressure


def test_one_output_sensitivity_matches_resimulations(spec):
    """Fast default check: dp_eye/dB_veins over a 5-G onset (same step argument as below)."""
    one = parametric_model(spec, "walls.veins.B")
    prof = rapid_onset(5.0, hold_s=1.0)
    kw = dict(t_end=5.0, dt=0.1, rtol=1e-10, atol=1e-10, outputs=("p_eye",))
    S = simulation_sensitivity(one, prof, "standard", **kw)
    h = 1e-3 * one.theta[0]
    Sp = simulation_sensitivity(one, prof, "standard", theta=one.theta + h, **kw)
    Sm = simulation_sensitivity(one, prof, "standard", theta=one.theta - h, **kw)
    fd = (Sp.outputs["p_eye"] - Sm.outputs["p_eye"]) / (2 * h)
    assert np.abs(fd - S.d_outputs["p_eye"][:, 0]).max() < 1e-3 * np.abs(fd).max()
    assert np.abs(fd).max() > 1e-3  # the veins' stiffness does move eye-level pressure


@pytest.mark.slow
def test_output_sensitivities_match_resimulations(pm, sim_sens):
    S, fds = sim_sens
    for j, (h, Sp, Sm) in enumerate(fds[1e-4]):
        for o in ("p_eye", "p_arch", "p_brain"):
            fd = (Sp.outputs[o] - Sm.outputs[o]) / (2 * h)
            ad = S.d_outputs[o][:, j]
            assert np.abs(fd - ad).max() < 1e-3 * np.abs(fd).max(), (pm.names[j], o)


@pytest.mark.slow
def test_summary_sensitivities_match_resimulations(pm, sim_sens):
    S, fds = sim_sens
    y, dy = S.outputs["p_eye"], S.d_outputs["p_eye"]
    m = min_sensitivity(S.t, y, dy)
    # a criterion crossed on the way down to the minimum
    crit = 0.5 * (y[0] + m["value"])
    c = crossing_sensitivity(S.t, y, dy, crit, gz=S.gz)
    assert c is not None and 1.0 < c["g"] < 5.0
    for j, (h, Sp, Sm) in enumerate(fds[1e-3]):
        fd_min = (Sp.outputs["p_eye"].min() - Sm.outputs["p_eye"].min()) / (2 * h)
        assert m["d"][j] == pytest.approx(fd_min, rel=1e-3, abs=1e-9), pm.names[j]
        cp = crossing_sensitivity(Sp.t, Sp.outputs["p_eye"], Sp.d_outputs["p_eye"], crit, gz=Sp.gz)
        cm = crossing_sensitivity(Sm.t, Sm.outputs["p_eye"], Sm.d_outputs["p_eye"], crit, gz=Sm.gz)
        fd_g = (cp["g"] - cm["g"]) / (2 * h)
        assert c["dg"][j] == pytest.approx(fd_g, rel=1e-3, abs=1e-9), pm.names[j]


def _problem_with(tmp_path, section: str):
    from antig.problem import problem_path

    src = problem_path("ror-7g").read_text()
    p = tmp_path / "with-sens.toml"
    p.write_text(src + "\n" + section + "\n")
    return p


def test_parameters_from_the_problem_file(tmp_path, spec):
    from antig.ocp.settings import load_optimization_problem
    from antig.sensitivity.optimal import sensitivity_parameters

    p = _problem_with(tmp_path, '[sensitivity]\nparameters = ["B", "levels.eye"]')
    names, where = sensitivity_parameters(load_optimization_problem(p))
    assert "[sensitivity]" in where
    assert resolve_parameters(names, spec, where) == [
        "walls.arteries.B", "walls.leg_veins.B", "walls.veins.B", "walls.ventricle.B", "levels.eye"]
    # the command line wins
    assert sensitivity_parameters(load_optimization_problem(p), "A")[0] == "A"
    bad = _problem_with(tmp_path, '[sensitivity]\nparameters = "B"')
    from antig.problem import ProblemFileError

    with pytest.raises(ProblemFileError, match="list of parameter names"):  # refused as the file is read
        load_optimization_problem(bad)
    unknown = _problem_with(tmp_path, '[sensitivity]\nparameters = ["walls.aorta.B"]')
    code = main(["sensitivity", str(unknown), "--out", str(tmp_path / "o")])
    assert code == 2


@pytest.mark.slow
def test_tolerance_g_sensitivity_matches_resimulations(spec):
    """dG_tol/dB_veins of the no-suit gradual-onset tolerance against re-simulations.

    Step 1e-3 relative as for the outputs; the crossing is interpolated on the same
    0.05-s grid in all three runs, so the difference measures the same quantity.
    """
    from antig.sensitivity import tolerance_sensitivity

    one = parametric_model(spec, "walls.veins.B")
    c = tolerance_sensitivity(one, suit="none")
    assert c is not None and 2.0 < c["g"] < 6.0
    h = 1e-3 * one.theta[0]
    g = []
    for sgn in (1, -1):
        S = simulation_sensitivity(one, gradual_onset(10.0, rate_g_per_s=0.1),
                                   "none", outputs=("p_eye",), theta=one.theta + sgn * h)
        g.append(crossing_sensitivity(S.t, S.outputs["p_eye"], S.d_outputs["p_eye"], 21.0, gz=S.gz)["g"])
    assert c["dg"][0] == pytest.approx((g[0] - g[1]) / (2 * h), rel=1e-3)


def test_one_sensitivity_run_builds_the_model_once(tmp_path, monkeypatch):
    """``antig sensitivity`` assembles the model once: the command line's early check of
    the names reads the catalogue of the model's one symbolic pass, and the parametric
    model (both its resting-state passes) and the solve specialise that pass. It was three
    (the names, then without and with the autoregulation references), four before that."""
    import antig.model.dae as dae_mod
    from antig.cli import main

    calls = []
    real = dae_mod.assemble
    monkeypatch.setattr(dae_mod, "assemble", lambda *a, **k: calls.append(a[1]) or real(*a, **k))
    rc = main(["sensitivity", "ror-7g", "--params", "walls.veins.B", "--intervals", "30", "--out", str(tmp_path / "s")])
    assert rc == 0
    assert calls == ["beat-averaged"], calls
