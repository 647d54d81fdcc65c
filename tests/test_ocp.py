"""antig solve: collocation optimum of the suit schedule, re-simulation, export, CLI."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from antig.cli import main
from antig.ocp.export import write_result
from antig.ocp.solve import load_optimization_problem, solve_problem
from antig.problem import ProblemFileError
from antig.simulate import read_suit_csv

ROOT = Path(__file__).resolve().parents[1]
ROR = ROOT / "problems" / "ror-7g-optimize.toml"
N_COARSE = 40


@pytest.fixture(scope="module")
def ror(tmp_path_factory):
    res = solve_problem(ROR, intervals=N_COARSE)
    out = tmp_path_factory.mktemp("ror")
    write_result(res, out)
    return res, out


def test_ror_optimal_and_margin(ror):
    res, _ = ror
    assert res.status == "optimal"
    assert res.min_margin_mmHg >= -0.5
    # no suit violates the constraint, so the optimum must inflate
    assert res.baselines["none"]["min_margin_mmHg"] < -0.5
    assert res.effort_kPa2_s > 0


def test_effort_below_standard_where_standard_keeps_margin(tmp_path):
    # a constraint the standard valve also meets: heart-level (arch) pressure >= 40 mmHg
    # throughout (its minimum is ~43 mmHg)
    text = (ROR.read_text().replace('signal = "p_eye"', 'signal = "p_arch"')
            .replace("min_mmHg = 21.0", "min_mmHg = 40.0").replace("from_s = 8.0", "from_s = 0.0"))
    p = tmp_path / "p.toml"
    p.write_text(text)
    res = solve_problem(p, intervals=N_COARSE)
    assert res.status == "optimal"
    assert res.baselines["standard"]["min_margin_mmHg"] >= 0
    assert res.min_margin_mmHg >= -0.5
    assert res.effort_kPa2_s < res.baselines["standard"]["effort_kPa2_s"]


def test_schedule_round_trip(ror, tmp_path):
    res, out = ror
    sched = read_suit_csv(out / "schedule.csv", tuple(res.problem.problem.model.suit.bladders))
    t = np.linspace(0, 25, 501)
    for b, prof in res.schedule.bladders.items():
        assert np.allclose(prof(t), sched.bladders[b](t), atol=1e-6)
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "optimal" and result["constraint"]["signal"] == "p_eye"
    assert (out / "solution.png").stat().st_size > 1000
    assert (out / "valve_table.csv").read_text().startswith("gz,suit_abdomen_kPa")
    # the CLI re-simulation with the exported schedule gives the solver's margin
    sim_out = tmp_path / "sim"
    rc = main(["simulate", str(out / "simulate.toml"), "--suit", str(out / "schedule.csv"), "--out", str(sim_out)])
    assert rc == 0
    import csv

    with (sim_out / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    t_s = np.array([float(r["t_s"]) for r in rows])
    p_eye = np.array([float(r["p_eye_mmHg"]) for r in rows])
    active = t_s >= 8.0  # the problem's constraint holds from 8 s
    assert abs((p_eye[active].min() - 21.0) - res.min_margin_mmHg) < 0.1


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="acceptance gap (issue 4): the effort is still grid-sensitive (5.6 % between "
                   "80 and 160 intervals on the first formulation); needs refinement where the constraint is active")
def test_objective_converges_with_intervals():
    res = solve_problem(ROR, intervals=80)
    fine = solve_problem(ROR, intervals=160)
    assert res.status == "optimal"
    assert fine.status == "optimal"
    assert abs(fine.effort_kPa2_s - res.effort_kPa2_s) / res.effort_kPa2_s < 0.01


INFEASIBLE = """
schema = "antig-problem/1"
name = "plateau-9g-2psi"
model = "reference-adult"
[profile]
kind = "rapid-onset"
peak_g = 9.0
hold_s = 5.0
[suit]
schedule = "optimize"
max_psi = 2.0
[constraint]
signal = "p_eye"
min_mmHg = 21.0
[solver]
intervals = 30
[simulation]
t_end_s = 12.0
"""


def test_infeasible_reports_violation(tmp_path, capsys):
    p = tmp_path / "inf.toml"
    p.write_text(INFEASIBLE)
    rc = main(["solve", str(p), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 3
    assert "Traceback" not in err
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    assert result["status"] == "infeasible"
    v = result["violation"]
    assert v["max_violation_mmHg"] > 0 and math.isfinite(v["t_max_violation_s"])


@pytest.mark.parametrize("section,key", [("constraint", "bogus"), ("objective", "weight"), ("solver", "degree")])
def test_unknown_keys(tmp_path, capsys, section, key):
    text = ROR.read_text().replace(f"[{section}]\n", f"[{section}]\n{key} = 1\n")
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ProblemFileError, match=key):
        load_optimization_problem(p)
    assert main(["solve", str(p), "--out", str(tmp_path / "o")]) == 2
    assert key in capsys.readouterr().err
