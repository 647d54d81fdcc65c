"""Causal suit commands (issue 20, item 2; antig.ocp.causal, docs/optimisation.md).

While G is below the valve's opening G the command stays at or below the ready pressure.
Checked against closed forms (the crossing of a ramp, the knots next to it) and on a small
ror-7g optimum, sampled on a 1-ms grid with the piecewise-linear commands the schedule
export and the re-simulation fly.
"""

from __future__ import annotations

import numpy as np
import pytest

from antig.ocp.causal import crossing_times, held_knots
from antig.ocp.settings import load_optimization_problem
from antig.problem import ProblemFileError
from antig.profiles import GProfile

#: IPOPT keeps bounds to ~1e-8 of the scaled decisions (10 kPa per unit): 1e-6 kPa
BOUND_TOL_KPA = 1e-6


def test_crossings_of_a_smoothed_ramp():
    """1 G until 2 s, 6 G/s to 7 G: G crosses 1.5 G once, going up, 1/12 s after the corner
    (the corner's smoothing moves it by less than 1e-3 s: the profile is linear there to
    ~exp(-corner distance / smoothing width)); and back down on the way off."""
    prof = GProfile([0.0, 2.0, 3.0, 10.0, 11.0, 14.0], [1.0, 1.0, 7.0, 7.0, 1.0, 1.0])
    up, down = crossing_times(prof, 1.5, 0.0, 14.0)
    assert up == pytest.approx(2.0 + 0.5 / 6.0, abs=1e-3)
    assert down == pytest.approx(11.0 - 0.5 / 6.0, abs=1e-3)
    assert abs(float(prof(up)) - 1.5) < 1e-9


def test_held_knots_on_and_off_the_crossing():
    prof = GProfile([0.0, 2.0, 3.0, 10.0], [1.0, 1.0, 7.0, 7.0])
    t_c = crossing_times(prof, 1.5, 0.0, 10.0)[0]
    # a knot on the crossing: held; the next knot (G above in between): free
    on = np.array([0.0, 1.0, t_c, 2.5, 5.0])
    assert held_knots(prof, on, 1.5).tolist() == [True, True, True, False, False]
    # no knot on it: both knots of the interval that holds the crossing are held
    off = np.array([0.0, 1.0, 2.2, 2.5, 5.0])
    assert held_knots(prof, off, 1.5).tolist() == [True, True, True, False, False]
    off2 = np.array([0.0, 1.0, 1.9, 2.5, 5.0])
    assert held_knots(prof, off2, 1.5).tolist() == [True, True, True, True, False]


def _solve(overrides):
    from antig.ocp.design import solve

    op = load_optimization_problem("ror-7g", 30, overrides=overrides)  # 16 is too coarse: infeasible
    return solve(op)


def _worst_below(res, opening_g=1.5):
    prof = res.problem.profile
    t = np.arange(res.t_knots[0], res.t_knots[-1], 1e-3)
    below = prof(t) < opening_g
    return max(float(np.max(np.interp(t, res.t_knots, c)[below], initial=0.0)) for c in res.commands_kPa.values())


@pytest.fixture(scope="module")
def causal_and_free():
    return _solve({}), _solve({"suit.causal": False})


def test_causal_optimum_waits_for_the_opening_g(causal_and_free):
    """The default (causal) optimum commands nothing while G < 1.5 G; the free one
    pre-inflates at 1 G (the defect of issue 20) and so spends less."""
    causal, free = causal_and_free
    assert causal.problem.settings.causal and causal.status == "optimal"
    assert _worst_below(causal) <= BOUND_TOL_KPA
    assert _worst_below(free) > 5.0
    assert free.effort_kPa2_s < causal.effort_kPa2_s


def test_ready_pressure_and_opening_g():
    res = _solve({"suit.ready_kPa": 1.0, "suit.opening_g": 2.0})
    assert res.status == "optimal"
    assert _worst_below(res, 2.0) <= 1.0 + BOUND_TOL_KPA
    # it uses the ready pressure: ahead of the onset the command sits at it
    assert _worst_below(res, 2.0) > 0.9


@pytest.mark.parametrize("key,value,words", [
    ("ready_kPa", 2.0, ["ready_kPa", "out of range"]),
    ("ready_kPa", -0.1, ["ready_kPa"]),
    ("causal", "yes", ["causal"]),
    ("opening_g", 0.5, ["opening_g"]),
])
def test_bad_causal_keys(key, value, words):
    with pytest.raises(ProblemFileError) as e:
        load_optimization_problem("ror-7g", 16, overrides={f"suit.{key}": value})
    for w in words:
        assert w in str(e.value)


def test_valve_table_worse_than_the_valve_says_so(causal_and_free):
    """Issue 20, item 4: the causal optimum depends on time (it inflates within a second
    of the onset, at G the valve passes at its lowest pressures), so condensed into a
    G-to-pressure table it keeps far less margin than the standard valve; the result says
    so with both numbers (messages, and stderr from the command line)."""
    causal, _ = causal_and_free
    chk, std = causal.valve_law["check"], causal.baselines["standard"]
    assert chk["min_margin_mmHg"] < std["min_margin_mmHg"] - 1.0
    msg = [m for m in causal.messages if "valve_table.csv" in m]
    assert len(msg) == 1
    assert f"{chk['min_margin_mmHg']:.2f}" in msg[0] and f"{std['min_margin_mmHg']:.2f}" in msg[0]


def test_solve_printout_explains_a_negative_margin_within_the_tolerance(tmp_path, capsys):
    """Issue 20, item 6: a re-simulated margin in [-0.5, 0) mmHg is accepted, and the
    printout says so and why (the 30-interval causal ror-7g ends there: -0.30 mmHg)."""
    import json

    from antig.cli import main

    assert main(["solve", "ror-7g", "--intervals", "30", "--out", str(tmp_path / "s")]) == 0
    out = capsys.readouterr()
    m = json.loads((tmp_path / "s" / "result.json").read_text())["constraint"]["min_margin_mmHg"]
    assert -0.5 <= m < 0
    assert "negative but within the 0.5-mmHg tolerance, and accepted" in out.out
    # and the valve table's warning reaches stderr with both numbers
    assert "valve_table.csv, flown as a G-valve law" in out.err
