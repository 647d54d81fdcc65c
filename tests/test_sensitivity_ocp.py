"""Post-optimal sensitivities of optimal schedules against warm-started re-solves.

Coarse grids (the derivative of the discretised optimum is what is checked, on any grid)
keep these affordable; they are still slow (IPOPT at tolerance 1e-10, six re-solves per
problem), hence the marker. The step is 3e-4 relative, cut to a quarter of the predicted
active-set step when that is shorter: near an active-set change the schedule bends
sharply and the O(h^2) truncation of a 1e-3 step reached 6e-4 on ror-7g (arterial A,
active set held over 6 %), at 3e-4 it is ~5e-5 while the re-solve noise (IPOPT tolerance
1e-10 over a 3e-4 step) stays ~1e-6: agreement 1e-3 asked where the active set holds.
ror-7g now uses IPOPT at 1e-12 and a 3e-3 step (its fixture says why).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from antig.cli import main
from antig.ocp.settings import load_optimization_problem
from antig.sensitivity.optimal import check_by_resolves, optimal_sensitivity

pytestmark = pytest.mark.slow


def _check_agreement(sens, check):
    for j, name in enumerate(sens.names):
        c = check[name]
        assert sens.kkt.valid[j], (name, sens.kkt.reasons[j])
        assert all(s == "Solve_Succeeded" for s in c["statuses"]), name
        assert c["rel_err_dJ"] < 1e-3, (name, c)
        assert c["rel_err_dJ_envelope"] < 1e-3, (name, c)
        assert c["rel_err_du"] < 1e-3, (name, c)
        # the chain rule and the envelope theorem agree far better than the FD check
        assert sens.dJ[j] == pytest.approx(sens.dJ_envelope[j], rel=1e-5)
    d = sens.kkt.diagnostics
    assert d["licq"] and d["sosc"]


@pytest.fixture(scope="module")
def ror():
    # IPOPT at 1e-12 and a 3e-3 step (still inside a quarter of the predicted active-set
    # step): since the C2 valve law (2026-12-18) the re-solves' noise at 1e-10 over a
    # 3e-4 step reached 2.4e-2 of du*/dp's peak (arteries A; it grew as the step shrank:
    # 0.12 at 1e-4, 0.57 at 3e-5, i.e. noise, not the KKT derivative). At 1e-12 and 3e-3
    # du*/dp agrees to 8.8e-5 (A) and 1.0e-4 (veins B), dJ*/dp to 1.6e-5 and 3.4e-5.
    import antig.sensitivity.optimal as so

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(so, "SENSITIVITY_TOL", 1e-12)
        # not causal: on 20 intervals the causal ror-7g is infeasible (30 are needed), and
        # this checks the KKT machinery against re-solves on the formulation it was sized for
        op = load_optimization_problem("ror-7g", 20, overrides={"suit.causal": False})
        sens = optimal_sensitivity(op, params="walls.arteries.A,walls.veins.B", intervals=20,
                                   fixed_schedule_margin=True)
        return sens, check_by_resolves(sens, rel_step=3e-3, band=None)


def test_ror_7g_post_optimal_matches_resolves(ror):
    _check_agreement(*ror)


def test_ror_7g_fixed_schedule_margin_matches_resimulation(ror):
    """d(min margin)/dp of the nominal schedule flown with the parameter changed."""
    from antig.simulate import simulate

    sens, _ = ror
    pm, st = sens.context["pm"], sens.context["settings"]
    prob = sens.context["problem"].problem
    j = sens.names.index("walls.veins.B")
    h = 1e-3 * sens.theta[j]
    vals = []
    for sgn in (1, -1):
        th = sens.theta.copy()
        th[j] += sgn * h
        pv, x0, _ = pm.at(th)
        r = simulate(pm.dae, prob.profile, suit=sens.result.schedule, t_end=sens.context["ocp"].t_end,
                     pressure_breathing=prob.pressure_breathing, dt=0.01, p=pv, x0=x0, rtol=1e-10, atol=1e-10)
        y = r[st.signal][r.t >= st.from_s - 1e-12]
        vals.append(y.min())
    fd = (vals[0] - vals[1]) / (2 * h)
    assert sens.d_margin_fixed[j] == pytest.approx(fd, rel=1e-3)


@pytest.fixture(scope="module")
def three():
    """The three-bladder problem: ror-7g with abdomen, thigh and calf scheduled separately
    (the shipped gor-9g-bladders, at 9 G near the circulation's collapse, does not solve on
    a 20-interval grid: IPOPT meets NaN wall-law evaluations and stops)."""
    from antig.ocp.settings import load_optimization_problem

    # not causal: with the commands held at 0 below 1.5 G the KKT system of this 20-interval
    # optimum fails the constraint-independence check (veins A; issue 24, degenerate active
    # sets), and on the causal ror-7g coarse grids are infeasible
    op = load_optimization_problem("ror-7g", 20, overrides={"suit.bladders": "separate", "suit.causal": False})
    sens = optimal_sensitivity(op, params="walls.veins.A,walls.arteries.B", intervals=20,
                               fixed_schedule_margin=False)
    # step 1e-3, not 3e-4: two calf commands sit on their lower bound 0, where an
    # interior-point solution stays s ~ mu / lam off it (1e-6 .. 1e-4 scaled) and every
    # re-solve ends at its own mu: they move by ~1e-5 kPa between re-solves, which a 3e-4
    # step turns into 1.8e-3 of the peak du (noise, the sign flips with the step), a 1e-3
    # step into 2e-4. The active set holds over 2.8e-2 (veins A) and 35 (arteries B) of the
    # parameter, so the O(h^2) truncation of a 1e-3 step stays ~1e-6.
    return sens, check_by_resolves(sens, rel_step=1e-3, band=None)


def test_three_bladders_post_optimal_matches_resolves(three):
    sens, check = three
    assert set(sens.du) == {"abdomen", "thigh", "calf"}
    # the bladders are scheduled separately: their schedules (and derivatives) differ
    assert np.abs(sens.commands_kPa["abdomen"] - sens.commands_kPa["calf"]).max() > 1.0
    _check_agreement(sens, check)


def test_cli_sensitivity_writes_outputs(tmp_path, capsys):
    out = tmp_path / "s"
    # 30 intervals: coarser grids of the causal ror-7g are infeasible
    code = main(["sensitivity", "ror-7g", "--params", "walls.veins.B", "--intervals", "30", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    rec = json.loads((out / "sensitivity.json").read_text())
    p = rec["parameters"]["walls.veins.B"]
    assert p["unit"] == "mmHg" and p["dJ_dp"] is not None
    assert p["normalised_dJ_dp"] == pytest.approx(p["value"] / rec["objective_kPa2_s"] * p["dJ_dp_envelope"])
    head = (out / "schedule_sensitivity.csv").read_text().splitlines()[0].split(",")
    assert head == ["t_s", "d_suit_abdomen_kPa_d_walls.veins.B", "d_suit_thigh_kPa_d_walls.veins.B",
                    "d_suit_calf_kPa_d_walls.veins.B"]
    assert (out / "sensitivity.png").stat().st_size > 1000
    # no clobbering without --force
    assert main(["sensitivity", "ror-7g", "--params", "walls.veins.B", "--intervals", "12", "--out", str(out)]) == 2
    assert np.isfinite(rec["timing"]["ratio_kkt_to_solve"])
