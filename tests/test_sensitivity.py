"""Sensitivities: parameter names, the KKT engine on toy NLPs with closed-form solutions,
the rest-state derivatives and the simulation sensitivities against finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from antig.cli import main
from antig.model import load_model
from antig.profiles import rapid_onset
from antig.sensitivity import (SensitivityError, crossing_sensitivity, min_sensitivity, nlp_sensitivity,
                               parameter_unit, parametric_model, resolve_parameters, simulation_sensitivity)
from antig.sensitivity import kkt as kkt_mod


@pytest.fixture(scope="module")
def spec():
    return load_model("reference-adult")


# --- parameter names ------------------------------------------------------------------
def test_short_names_expand_to_every_wall_group(spec):
    assert resolve_parameters("A,B", spec) == [
        "walls.arteries.A", "walls.veins.A", "walls.ventricle.A",
        "walls.arteries.B", "walls.veins.B", "walls.ventricle.B"]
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


def test_parameter_units():
    assert parameter_unit("walls.veins.B") == "mmHg"
    assert parameter_unit("walls.veins.A") == "1"
    assert parameter_unit("levels.eye") == "cm"
    assert parameter_unit("reflex.effectors.hr.delay") == "s"
    assert parameter_unit("tissue_pressure_per_g.calf") == "mmHg/G"


def test_cli_unknown_parameter_exit_2(capsys, tmp_path):
    code = main(["sensitivity", "problems/ror-7g-optimize.toml", "--params", "A,Q", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert "unknown parameter 'Q'" in err and "walls.arteries.A" in err
    assert "Traceback" not in err


def test_cli_refuses_existing_directory(capsys, tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    code = main(["sensitivity", "problems/ror-7g-optimize.toml", "--params", "A", "--out", str(tmp_path)])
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
    assert d["method"].startswith("Lanczos")
    assert d["licq"] and d["sosc"]
    assert d["reduced_hessian_min_eig"] == pytest.approx(2.0, rel=1e-5)
    assert d["licq_sigma_min"] == pytest.approx(np.sqrt(2.0), rel=1e-5)  # A = (1, 1) on the free vars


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
        (pp, xp, zp), (pmv, xm, zm) = pm.at(tp), pm.at(tm)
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
    fds = []
    # step 1e-3 relative: with tolerances 1e-10 the re-simulation noise is ~1e-10 * 100 mmHg /
    # (2e-3 theta), the O(h^2) truncation ~1e-6 relative; 1e-3 agreement asked (1e-5 measured)
    for j in range(len(pm.names)):
        h = 1e-3 * abs(pm.theta[j])
        tp, tm = pm.theta.copy(), pm.theta.copy()
        tp[j] += h
        tm[j] -= h
        fds.append((h, simulation_sensitivity(pm, prof, "standard", theta=tp, **kw),
                    simulation_sensitivity(pm, prof, "standard", theta=tm, **kw)))
    return nominal, fds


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
    for j, (h, Sp, Sm) in enumerate(fds):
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
    for j, (h, Sp, Sm) in enumerate(fds):
        fd_min = (Sp.outputs["p_eye"].min() - Sm.outputs["p_eye"].min()) / (2 * h)
        assert m["d"][j] == pytest.approx(fd_min, rel=1e-3, abs=1e-9), pm.names[j]
        cp = crossing_sensitivity(Sp.t, Sp.outputs["p_eye"], Sp.d_outputs["p_eye"], crit, gz=Sp.gz)
        cm = crossing_sensitivity(Sm.t, Sm.outputs["p_eye"], Sm.d_outputs["p_eye"], crit, gz=Sm.gz)
        fd_g = (cp["g"] - cm["g"]) / (2 * h)
        assert c["dg"][j] == pytest.approx(fd_g, rel=1e-3, abs=1e-9), pm.names[j]
