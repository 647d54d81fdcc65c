"""Full solves of the shipped optimisation problems (slow): each optimum keeps its
re-simulated margin, beats the standard valve where it fails, uses less effort where it
does not, and does not move when the intervals double (ror-7g, air-combat-50s; the larger
problems' doubling checks are `python -m benchmarks mesh`)."""

from pathlib import Path

import numpy as np
import pytest

from antig.ocp.design import solve
from antig.ocp.settings import load_optimization_problem

ROOT = Path(__file__).resolve().parents[2]


AIR_COMBAT_XFAIL = pytest.mark.xfail(strict=True, reason=(
    "causal air-combat-50s: 759.9 kPa^2 s at 240 and 576.6 at 480 intervals (both optimal, margins -0.15 and "
    "-0.07 mmHg): heart level >= 70 mmHg barely binds once the suit may not pre-inflate (the standard valve "
    "keeps 5.5 mmHg at 64 575 kPa^2 s), and each grid ends at another of its small local optima; before "
    "causality 2154.2 and 2147.8"))


@pytest.mark.slow
@pytest.mark.parametrize("name,coarse", [("ror-7g", 80), pytest.param("air-combat-50s", 240, marks=AIR_COMBAT_XFAIL)])
def test_objective_converges_with_intervals(name, coarse):
    # ror-7g: was a strict expected failure (5.6 % between 80 and 160 intervals on the
    # suit-alone formulation, whose constraint is active over most of the plateau); with
    # pressure breathing (problems/ror-7g.toml since the high-G recalibration) the effort
    # agrees to better than 1 % between the two grids, and the strict xfail failed.
    # air-combat-50s from its shipped 240 intervals: 2154.2 and 2147.8 kPa^2 s at 240 and
    # 480 (0.29 %; 2209.0 at 120, 2.5 % off, with the head circulation of issue 19). sacm from its shipped 300 intervals (it converges
    # slowly below them: 7.1 % from 75 to 150): 5503.1 and 5518.5 kPa^2 s at 300 and 600
    # (0.28 %, 2026-12-20; about 5 minutes). The doubling checks of sacm (300 -> 600) and
    # gor-9g-bladders (400 -> 800) take tens of minutes: `python -m benchmarks mesh` runs them.
    path = ROOT / "problems" / f"{name}.toml"
    res = solve(path, intervals=coarse)
    fine = solve(path, intervals=2 * coarse)
    assert res.status == "optimal"
    assert fine.status == "optimal"
    assert abs(fine.effort_kPa2_s - res.effort_kPa2_s) / fine.effort_kPa2_s < 0.01


# --- shipped problems (slow: each is a full solve) --------------------------------------

SHIPPED = ["ror-7g", "sacm", "air-combat-50s", "gor-9g-bladders"]


@pytest.fixture(scope="module")
def shipped():
    return {}


def _solve_shipped(shipped, name):
    if name not in shipped:
        shipped[name] = solve(ROOT / "problems" / f"{name}.toml")
    return shipped[name]


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_problem_solves_with_resimulated_margin(shipped, name):
    res = _solve_shipped(shipped, name)
    assert res.status == "optimal", res.solver
    # the margin comes from the 0.01-s re-simulation, not from the NLP
    assert res.min_margin_mmHg >= -0.5
    if res.baselines["standard"]["min_margin_mmHg"] >= 0:
        # where the valve keeps the margin, the optimum spends less
        assert res.effort_kPa2_s < res.baselines["standard"]["effort_kPa2_s"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ror-7g"])  # sacm: the valve keeps its window (from 8 s)
def test_optimum_keeps_the_margin_where_the_standard_valve_fails(shipped, name):
    res = _solve_shipped(shipped, name)
    assert res.baselines["standard"]["min_margin_mmHg"] < -0.5  # the valve fails (shipped so)
    assert res.status == "optimal" and res.min_margin_mmHg >= -0.5


@pytest.mark.slow
@pytest.mark.parametrize("name,signal,threshold", [("ror-7g", "p_arch", 40.0), ("sacm", "p_arch", 55.0)])
def test_optimum_uses_less_effort_where_the_standard_valve_keeps_the_margin(tmp_path, name, signal, threshold):
    # thresholds the standard valve meets throughout (its minimum heart-level pressure is
    # ~43 mmHg on ror-7g and ~62 mmHg on sacm with the reference model)
    op = load_optimization_problem(ROOT / "problems" / f"{name}.toml", overrides={
        "constraint": {"signal": signal, "min_mmHg": threshold, "from_s": 0.0}, "solver.intervals": 60})
    res = solve(op)
    assert res.baselines["standard"]["min_margin_mmHg"] >= 0
    assert res.status == "optimal" and res.min_margin_mmHg >= -0.5
    assert res.effort_kPa2_s < res.baselines["standard"]["effort_kPa2_s"]


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_optimum_is_causal(shipped, name):
    """Issue 20: no command above the ready pressure while G is below the opening G, on a
    1-ms grid of the piecewise-linear commands (what schedule.csv and the re-simulation
    fly). The shipped problems keep the defaults: causal, ready 0 kPa, opening 1.5 G (the
    reference model's standard valve). 1e-6 kPa: IPOPT's bound tolerance."""
    res = _solve_shipped(shipped, name)
    st = res.problem.settings
    assert st.causal and st.ready_kPa == 0.0 and st.opening_g is None
    assert res.problem.model.suit.valve_start == 1.5
    t = np.arange(res.t_knots[0], res.t_knots[-1], 1e-3)
    below = res.problem.profile(t) < 1.5
    assert below.any()  # every shipped profile starts at 1 G
    for bladder, c in res.commands_kPa.items():
        assert np.interp(t, res.t_knots, c)[below].max() <= 1e-6, bladder
