"""Smoke test of the benchmark harness (``python -m benchmarks solve --quick``).

It keeps the harness from rotting: the child-process worker, the antig default path, a
fast-path variant, both baselines and the results file are exercised on a tiny problem
(30 intervals, 1 repeat, a 30-s CPU cap on the scipy baseline). The numbers themselves are
not checked (they are measurements), only that they were measured and recorded.
"""

import json

import pytest

pytestmark = pytest.mark.slow  # ~1-2 min on 2 busy cores (several child processes)


def test_solve_benchmark_quick_writes_results(tmp_path, capsys):
    from benchmarks.solve import main

    out = tmp_path / "latest.json"
    # 30 intervals: coarser grids of the causal ror-7g are infeasible
    rc = main(["--quick", "--sizes", "30", "--fast-size", "30", "--variants", "default,lbfgs",
               "--only", "sizes,fastpaths,baselines,resolve,sensitivity,pulsatile",
               "--scipy-cap", "30", "--controls", "3", "--output", str(out)])
    assert rc == 0
    data = json.loads(out.read_text())["benchmarks"]["solve"]
    s = data["sizes"]["30"]["summary"]
    assert s["status"] == "ok" and s["repeats_done"] == 1
    assert s["solve_s_median"] > 0 and s["build_s_median"] > 0 and s["iterations_median"] > 0
    # the child reports its own peak RSS: importing casadi alone takes > 50 MB
    assert s["peak_rss_mb"] > 50
    assert s["return_status"] == "Solve_Succeeded"
    fp = data["fastpaths"]["variants"]
    assert fp["default"]["summary"]["solve_cpu_s_median_over_default"] == pytest.approx(1.0)
    assert fp["lbfgs"]["summary"]["iterations_median"] > 0
    b = data["baselines"]
    # At 30 intervals the two are different discretisations: the Opti baseline's mesh is
    # uniform, antig's sits on the G knots and the constraint start, and on the uniform
    # 4-interval mesh the pressure-breathing ror-7g is infeasible (IPOPT says so). The
    # smoke test checks that the status and a finite objective are recorded; the
    # objective comparison belongs to the full-size benchmark, where both meshes resolve
    # the problem (two different 4-interval meshes of the head circulation's problem
    # differ by ~20 %: 47 158 against 58 141 kPa^2 s).
    # (or its quick CPU cap: a recorded outcome too)
    assert b["opti"]["summary"]["return_status"] in ("Solve_Succeeded", "Infeasible_Problem_Detected",
                                                     "Solved_To_Acceptable_Level", "Maximum_CpuTime_Exceeded")
    if b["opti"]["summary"]["return_status"] == "Solve_Succeeded":
        assert 0 < b["opti"]["summary"]["objective_kPa2_s_median"] < float("inf")
    sc = b["scipy"]["summary"]
    assert sc["status"] in ("reached", "cap", "converged", "failed") and sc["simulations"] >= 1
    assert set(data["targets"]) == {"resolve_s", "first_solve_incl_build_s", "scipy_ratio", "solve_exponent",
                                    "peak_rss_3000_mb"}
    assert "intervals" in capsys.readouterr().out
