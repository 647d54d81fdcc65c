"""antig solve: collocation optimum of the suit schedule, re-simulation, export, CLI."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from antig.cli import main
from antig.ocp.export import write_result
from antig.ocp.design import solve
from antig.ocp.settings import load_optimization_problem
from antig.problem import ProblemFileError
from antig.simulate import read_suit_csv

ROOT = Path(__file__).resolve().parents[1]
ROR = ROOT / "problems" / "ror-7g.toml"
N_COARSE = 40


@pytest.fixture(scope="module")
def ror(tmp_path_factory):
    res = solve(ROR, intervals=N_COARSE)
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


def test_schedule_round_trip(ror, tmp_path):
    res, out = ror
    sched = read_suit_csv(out / "schedule.csv", tuple(res.problem.problem.model.suit.bladders))
    t = np.linspace(0, 25, 501)
    for b, prof in res.schedule.bladders_kPa.items():
        assert np.allclose(prof(t), sched.bladders_kPa[b](t), atol=1e-6 * 0.133322387415)  # 1e-6 mmHg, in kPa
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "optimal" and result["constraint"]["signal"] == "p_eye"
    assert (out / "solution.png").stat().st_size > 1000
    assert (out / "valve_table.csv").read_text().startswith("gz,suit_abdomen_cmd_kPa")
    # the CLI re-simulation with the exported schedule gives the solver's margin
    sim_out = tmp_path / "sim"
    rc = main(["simulate", str(out / "simulate.toml"), "--suit", str(out / "schedule.csv"), "--out", str(sim_out)])
    assert rc == 0
    import csv

    with (sim_out / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    t_s = np.array([float(r["t_s"]) for r in rows])
    p_eye = np.array([float(r["p_eye_mmHg"]) for r in rows])
    active = t_s >= result["constraint"]["from_s"]  # the problem's constraint holds from 8 s
    assert abs((p_eye[active].min() - result["constraint"]["min_mmHg"]) - res.min_margin_mmHg) < 0.1


def test_initial_guess_from_a_schedule_csv(ror, tmp_path):
    """``[solver] initial_guess = "FILE.csv"``: the simulation of that schedule starts the
    cold solve. Seeded with its own optimum (schedule.csv, same grid), IPOPT must return to
    the same optimum in fewer iterations than from the standard valve's simulation."""
    res, out = ror
    # the schedule beside the problem file: a problem names only files in its own folder
    (tmp_path / "guess").mkdir()
    (tmp_path / "guess" / "schedule.csv").write_bytes((out / "schedule.csv").read_bytes())
    text = ROR.read_text().replace('tol = 1e-6', 'tol = 1e-6\ninitial_guess = "guess/schedule.csv"')
    p = tmp_path / "seeded.toml"
    p.write_text(text)
    op = load_optimization_problem(p, N_COARSE)
    assert op.settings.initial_guess.source.endswith("schedule.csv")
    seeded = solve(op)
    assert seeded.status == "optimal"
    assert seeded.solver["initial_guess"].endswith("schedule.csv")
    assert res.solver["initial_guess"] == "standard"
    # the same NLP solved to tol 1e-6 (scaled): objectives agree to ~1e-6 relative; the
    # schedule.csv rounding (1e-4 kPa) and the 0.01-s re-simulation move the start point
    assert abs(seeded.objective - res.objective) < 1e-4 * res.objective
    # fewer iterations, not none: IPOPT's duals and barrier start cold (mu from 0.1 down
    # to tol takes ~15 iterations even from the optimum; 17 against 31 measured)
    assert seeded.solver["iterations"] < res.solver["iterations"]


def test_mesh_sequence_reaches_the_cold_optimum_with_fewer_fine_iterations():
    """``[solver] mesh_sequence`` (default on): 80 intervals are solved on 40 first, and the
    40-interval optimum's re-simulation starts the 80-interval NLP. ror-7g has one optimum
    (cold and sequenced solves agree on every grid measured: 46 983.0 kPa^2 s both ways at
    300 intervals), so the sequenced objective must equal the cold one to IPOPT's
    tolerance (1e-6 on the O(1) scaled objective: 1e-5 relative allows for both ends),
    with fewer iterations on the 80-interval grid itself."""
    from antig.ocp.design import MESH_SEQUENCE_MIN_INTERVALS, ProtectionOCP

    n = 2 * MESH_SEQUENCE_MIN_INTERVALS
    seq = ProtectionOCP(load_optimization_problem(ROR, n))
    cold = ProtectionOCP(load_optimization_problem(ROR, n, overrides={"solver.mesh_sequence": False}))
    assert seq.sequenced and not cold.sequenced and cold.coarse() is None
    assert seq.coarse().transcription.N == n // 2 and seq.coarse().coarse() is None
    r_seq, r_cold = seq.solve(), cold.solve()
    assert r_seq.status == r_cold.status == "optimal"
    (level,) = r_seq.solver["mesh_sequence"]
    assert level["intervals"] == n // 2 and level["status"] == "optimal"
    assert r_cold.solver["mesh_sequence"] == []
    assert abs(r_seq.objective - r_cold.objective) < 1e-5 * r_cold.objective
    # iterations count the whole run; the fine grid's own share is what the seed cuts
    assert r_seq.solver["iterations"] - level["iterations"] < r_cold.solver["iterations"]
    # neither a warm re-solve nor a solve started from a given schedule goes through it
    assert seq.solve(warm_start=r_seq).solver["mesh_sequence"] == []
    assert seq.solve(initial_guess=r_seq.schedule).solver["mesh_sequence"] == []


def test_smoothness_continuation_reaches_the_direct_optimum_through_smoother_steps():
    """``[objective] smoothness_continuation = [1.0, 0.1]`` on ror-7g (one optimum): the
    cold solve solves smoothness 1.0, then 0.1 started from it, then the problem's 1e-3
    started from that, and ends at the direct solve's optimum (to 1e-5 relative, IPOPT's
    1e-6 on the O(1) scaled objective at both ends). Each step's optimum costs more than
    the next, since a larger weight adds a larger nonnegative term: J_w1(u1) >= J_w2(u1)
    >= J_w2(u2) where u2 is the w2 optimum (holds for the optimum that the next step
    reaches from u1, unless IPOPT stops at a worse point)."""
    from antig.ocp.design import ProtectionOCP

    over = {"solver.mesh_sequence": False, "solver.intervals": 40}
    direct = ProtectionOCP(load_optimization_problem(ROR, overrides=over))
    cont = ProtectionOCP(load_optimization_problem(
        ROR, overrides={**over, "objective.smoothness_continuation": [1.0, 0.1]}))
    assert cont.continued and not direct.continued and direct.smoother() is None
    step = cont.smoother()
    assert step.problem.settings.smoothness == 0.1 and step.problem.settings.smoothness_continuation == (1.0,)
    assert step.smoother().problem.settings.smoothness == 1.0 and step.smoother().smoother() is None
    r_d, r_c = direct.solve(), cont.solve()
    assert r_d.status == r_c.status == "optimal"
    s1, s2 = r_c.solver["smoothness_continuation"]
    assert (s1["smoothness"], s2["smoothness"]) == (1.0, 0.1)
    assert s1["status"] == s2["status"] == "optimal"
    assert s1["objective"] >= s2["objective"] >= r_c.objective
    assert r_c.solver["mesh_sequence"] == [] and r_d.solver["smoothness_continuation"] == []
    assert abs(r_c.objective - r_d.objective) < 1e-5 * r_d.objective
    # the run's iterations include the steps'
    assert r_c.solver["iterations"] > s1["iterations"] + s2["iterations"]
    # neither a warm re-solve nor a solve started from a given schedule goes through it
    assert cont.solve(warm_start=r_c).solver["smoothness_continuation"] == []
    assert cont.solve(initial_guess=r_c.schedule).solver["smoothness_continuation"] == []


def test_failed_backoff_keeps_the_accepted_solution_and_its_status():
    """On 4 intervals the re-simulated margin of ror-7g's optimum is short, and a local
    back-off re-solve (threshold raised by the shortfall) is infeasible for IPOPT. The
    result is the last accepted solution, so ``return_status`` and ``backoff_mmHg`` are
    that solve's (regression: they were the failed attempt's, "Infeasible_Problem_Detected"
    beside status "optimal", and its back-off), the failed attempt is recorded apart, and
    the margin reported is the re-simulation of the schedule returned."""
    # not causal: the 4-interval causal problem is infeasible (the back-off mechanics are
    # what is tested)
    res = solve(load_optimization_problem(ROR, 4, overrides={"suit.causal": False}))
    assert res.status == "optimal"
    assert res.solver["return_status"] == "Solve_Succeeded"
    assert res.solver["backoff_failed"] == "Infeasible_Problem_Detected"
    assert res.solver["backoff_mmHg"] >= 0.0  # the accepted solve's (0 if the first re-solve failed)
    assert res.min_margin_mmHg < -0.5  # what the re-simulation of the accepted solution says


def test_mesh_sequences_are_nested():
    """Halving exactly: the sequence on 2N intervals is [2N] followed by the sequence on N,
    so a mesh-doubling check compares a solve with the solve that seeded it."""
    from antig.ocp.design import ProtectionOCP

    def chain(ocp):
        out = []
        while ocp is not None:
            out.append(ocp.transcription.N)
            ocp = ocp.coarse()
        return out

    a = chain(ProtectionOCP(load_optimization_problem(ROR, 90)))
    b = chain(ProtectionOCP(load_optimization_problem(ROR, 180)))
    assert a == [90, 45] and b == [180, 90, 45]


def test_mesh_sequence_must_be_a_boolean(tmp_path):
    with pytest.raises(ProblemFileError, match="mesh_sequence"):
        load_optimization_problem(ROR, overrides={"solver.mesh_sequence": "yes"})
    with pytest.raises(ProblemFileError, match="maneuver-limit problems solve on one grid"):
        load_optimization_problem(ROOT / "problems" / "max-onset.toml", overrides={"solver.mesh_sequence": False})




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
# not causal: with the commands held at 0 below 1.5 G the elastic re-solve of this clearly
# infeasible problem also reaches the 100-iteration cap (the slow infeasibility report of
# issue 20; result.json then says violation.converged = false, status "failed")
causal = false
[constraint]
signal = "p_eye"
min_mmHg = 21.0
[solver]
intervals = 15
# IPOPT wanders on this clearly infeasible problem rather than declaring it so (1000
# iterations, then as many in the valve-width homotopy: 6 minutes at 30 intervals); the
# test is about the elastic report, which a capped first solve reaches as well
max_iter = 100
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
    assert v["max_violation_mmHg"] > 0 and math.isfinite(v["t_max_violation_s"]) and v["converged"]


@pytest.mark.parametrize("section,key", [("constraint", "bogus"), ("objective", "weight"), ("solver", "degree")])
def test_unknown_keys(tmp_path, capsys, section, key):
    text = ROR.read_text().replace(f"[{section}]\n", f"[{section}]\n{key} = 1\n")
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ProblemFileError, match=key):
        load_optimization_problem(p)
    assert main(["solve", str(p), "--out", str(tmp_path / "o")]) == 2
    assert key in capsys.readouterr().err


# --- parametric NLP -------------------------------------------------------------------

@pytest.fixture(scope="module")
def small_tr():
    from antig.model.dae import build_dae
    from antig.ocp.design import build_transcription

    # without pressure breathing, so that G is the only exogenous input (the G-as-decision
    # hook test compares layouts with one exogenous row) and not causal (G as a decision
    # refuses the causal bounds, and the crossing of the opening G would add a knot)
    op = load_optimization_problem(ROR, intervals=10, overrides={"suit.pressure_breathing": False,
                                                                  "suit.causal": False})
    dae = build_dae(op.problem.model, "beat-averaged")
    t0, t_end = float(op.problem.profile.knots[0][0]), float(op.problem.t_end_s)
    return op, dae, build_transcription(dae, op.problem.profile, op.settings, t0, t_end)


def test_parameter_vector_recomputes_rest_state(small_tr):
    import casadi as ca

    op, dae, tr = small_tr
    assert [tr.p_names[i] for i in tr.ix_p_model] == dae.p_names
    assert np.array_equal(tr.p_default[tr.ix_p_model], dae.p_values)
    assert np.array_equal(tr.p_default[tr.ix_p_x0], dae.x_rest)
    iA = dae.index("p", "walls.arteries.A")
    A_new = 1.1 * dae.p_values[iA]
    P = tr.parameter_vector({"walls.arteries.A": A_new})
    assert P[tr.ix_p_model][iA] == A_new
    x0 = P[tr.ix_p_x0]
    assert np.abs(x0 - dae.x_rest).max() > 1e-3  # the stiffer arteries move the resting state
    # independent check: the new initial state is an equilibrium of the DAE at 1 G, no suit,
    # with the new parameters (tolerance: rest_state's Newton tolerance 1e-10 times 1e3)
    z = ca.rootfinder("z", "newton", ca.Function("g", [dae.z], [ca.substitute(
        dae.function()(0.0, x0, dae.z, dae.u_rest(), P[tr.ix_p_model])[1], dae.t, 0.0)]))(dae.z_rest)
    ode = np.array(dae.function()(0.0, x0, z, dae.u_rest(), P[tr.ix_p_model])[0]).ravel()
    assert np.abs(ode).max() < 1e-7
    with pytest.raises(KeyError, match="walls.nope.A"):
        tr.parameter_vector({"walls.nope.A": 1.0})


def test_profile_samples_are_parameters(small_tr):

    op, dae, tr = small_tr
    gz = tr.p_default[tr.ix_p_e][0]
    assert np.allclose(gz, op.problem.profile(tr.t_colloc), atol=1e-9)
    prof = op.problem.profile
    P = tr.parameter_vector(profile=prof)
    assert np.array_equal(P, tr.p_default)


def test_g_as_decision_hook(small_tr):
    """G as decisions fixed (lbx = ubx) to the samples gives the same constraints as G as parameters."""
    import casadi as ca

    from antig.ocp.design import build_transcription

    op, dae, tr = small_tr
    st = replace_settings(op.settings, pressure_breathing=False)
    tr_g = build_transcription(dae, op.problem.profile, st, tr.t0, tr.t_end, g_as_decision=True)
    assert tr_g.ix_e.shape == (1, tr.t_colloc.size) and tr_g.ix_p_e is None
    rng = np.random.default_rng(0)
    w = rng.uniform(0.5, 1.5, tr.n_w)
    w_g = np.zeros(tr_g.n_w)
    # the decision layouts agree except for the G block inserted after the commands
    keep = np.setdiff1d(np.arange(tr_g.n_w), tr_g.ix_e.ravel())
    w_g[keep] = w
    w_g[tr_g.ix_e[0]] = tr.p_default[tr.ix_p_e][0]
    g1 = np.array(ca.Function("g", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["g"]])(w, tr.p_default)).ravel()
    g2 = np.array(ca.Function("g", [tr_g.nlp["x"], tr_g.nlp["p"]], [tr_g.nlp["g"]])(w_g, tr_g.p_default)).ravel()
    assert np.allclose(g1, g2, rtol=1e-12, atol=1e-12)


def replace_settings(st, **kw):
    from dataclasses import replace

    return replace(st, **kw)


@pytest.mark.slow
def test_resolve_without_rebuild_matches_fresh_build():
    """A parameter change through P (warm start) equals a solve of an NLP built with the new values."""
    from antig.ocp.design import ProtectionOCP
    from antig.model.variants import variant_dae
    from antig.ocp.design import build_transcription

    ocp = ProtectionOCP(ROR, intervals=N_COARSE)
    r0 = ocp.solve(backoff=False)
    iA = ocp.dae.index("p", "walls.arteries.A")
    new = {"walls.arteries.A": 1.05 * ocp.dae.p_values[iA]}
    r1 = ocp.solve(params=new, warm_start=r0, backoff=False)
    assert r0.status == r1.status == "optimal"
    assert r1.solver["iterations"] < r0.solver["iterations"]
    fresh = ProtectionOCP(ROR, intervals=N_COARSE)
    fresh.dae = variant_dae(fresh.dae, new)
    fresh.transcription = build_transcription(fresh.dae, fresh.problem.problem.profile, fresh.problem.settings,
                                              fresh.t0, fresh.t_end)
    fresh._solvers = {}
    # the NLP built with the new values, started at the warm re-solve's optimum: if the two
    # NLPs are the same, that point is already an optimum of the fresh one, which IPOPT
    # confirms in a few iterations without moving (a cold solve may find another local
    # optimum of this nonconvex NLP: with the head circulation, 0.14 % apart at 40 intervals)
    r2 = fresh.solve(backoff=False, warm_start=r1)
    assert np.array_equal(r2.nlp_solution["p"], r1.nlp_solution["p"])
    assert r2.solver["iterations"] <= 5
    assert abs(r1.objective - r2.objective) < 1e-6 * r2.objective
    # the parameter moved the objective by much more
    assert abs(r1.objective - r0.objective) > 1e-3 * r0.objective


# --- problem files ----------------------------------------------------------------------

PULSATILE = ROOT / "benchmarks" / "problems" / "ror-5g-pulsatile.toml"


@pytest.mark.parametrize("old,new,key,base", [(*row, ROR) for row in [
    ("max_kPa = 69.0", "max_kPa = -5.0", "max_kPa"),                      # negative bound
    ("min_mmHg = 14.1", 'min_mmHg = "14.1"', "min_mmHg"),                 # a string
    ("[suit]\n", "[suit]\nbogus_psi = 1\n", "bogus_psi"),                 # unknown key
    ('kind = "effort"', 'kind = "energy"', "kind"),                       # unknown objective
    ('transcription = "collocation"', 'transcription = "pseudo"', "transcription"),
    ("[suit]\n", "[suit]\ndelay_s = -0.1\n", "delay_s"),                  # negative delay
    ('transcription = "collocation"', 'transcription = "collocation"\nhomotopy = "always"', "homotopy"),
    ('transcription = "collocation"', 'transcription = "collocation"\ninitial_guess = "zero"', "initial_guess"),
    ('transcription = "collocation"', 'transcription = "collocation"\ninitial_guess = "no-such.csv"', "initial_guess"),
    # the smoothness continuation: a list, strictly decreasing, above the problem's weight,
    # and not with the mesh sequence (which ror-7g turns on)
    ("smoothness = 1e-3", "smoothness = 1e-3\nsmoothness_continuation = 3.0", "smoothness_continuation"),
    ("smoothness = 1e-3", "smoothness = 1e-3\nsmoothness_continuation = [1.0, 3.0]", "smoothness_continuation"),
    ("smoothness = 1e-3", "smoothness = 1e-3\nsmoothness_continuation = [1e-4]", "smoothness_continuation"),
    ("smoothness = 1e-3", "smoothness = 1e-3\nsmoothness_continuation = [1.0]", "smoothness_continuation"),
]] + [(*row, PULSATILE) for row in [  # what the pulsatile phase clock does not offer
    ('kind = "effort"', 'kind = "peak"', "kind"),
    ('transcription = "collocation"', 'transcription = "multiple-shooting"', "transcription"),
    ('kind = "effort"', 'kind = "effort"\nsmoothness_continuation = [1.0]', "smoothness_continuation"),
]])
def test_bad_problem_file_exit_2_one_line(tmp_path, capsys, old, new, key, base):
    text = base.read_text()
    assert old in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(old, new, 1))
    with pytest.raises(ProblemFileError, match=key):
        load_optimization_problem(p)
    assert main(["solve", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and key in err and str(p) in err
    assert len(err.splitlines()) == 1


def test_csv_profile_with_non_monotone_time_exit_2(tmp_path, capsys):
    csv = tmp_path / "g.csv"
    csv.write_text("t_s,gz\n0,1\n2,3\n1.5,4\n5,1\n")
    text = ROR.read_text()
    start, end = text.index("[profile]"), text.index("[suit]")
    p = tmp_path / "csv.toml"
    p.write_text(text[:start] + '[profile]\nkind = "csv"\nfile = "g.csv"\n\n' + text[end:])
    assert main(["solve", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and "1.5" in err and len(err.splitlines()) == 1


def test_kpa_and_psi_keys_agree(tmp_path):
    text = ROR.read_text().replace("max_kPa = 69.0", "max_psi = 10.0").replace(
        "rate_limit_kPa_per_s = 50.0", "rate_limit_psi_per_s = 5.0")
    p = tmp_path / "psi.toml"
    p.write_text(text)
    st = load_optimization_problem(p).settings
    # 1 psi = 6.894757 kPa (units.py); independent constant here
    assert st.max_kPa == pytest.approx(68.94757, rel=1e-6)
    assert st.rate_limit_kPa_per_s == pytest.approx(34.473785, rel=1e-6)


def test_overrides():
    op = load_optimization_problem(ROR, overrides={"constraint.min_mmHg": 25.0, "suit": {"max_psi": 4.0},
                                                   "solver.intervals": 30})
    assert op.settings.min_mmHg == 25.0 and op.settings.intervals == 30
    assert op.settings.max_kPa == pytest.approx(4 * 6.894757, rel=1e-6)
    with pytest.raises(ProblemFileError, match="min_mmHg"):
        load_optimization_problem(ROR, overrides={"constraint.min_mmHg": "high"})


def test_delay_s_reaches_the_model(tmp_path):
    p = tmp_path / "d.toml"
    p.write_text(ROR.read_text().replace("[suit]\n", "[suit]\ndelay_s = 0.4\n"))
    assert load_optimization_problem(p).problem.model.suit.delay == 0.4




def test_local_backoff_only_where_the_resimulation_falls_short():
    from types import SimpleNamespace

    from antig.ocp.design import local_backoff
    from antig.ocp.settings import OCPSettings

    N, d = 10, 3
    t_grid = np.linspace(0.0, 10.0, N + 1)
    tr = SimpleNamespace(N=N, t_grid=t_grid, t_colloc=np.zeros(N * d))
    t = np.linspace(0.0, 10.0, 1001)
    sig = 21.0 + np.where((t > 5.2) & (t < 5.6), -2.0, 1.0)  # a 2-mmHg dip inside interval 5
    resim = type("R", (), {"t": t, "__getitem__": lambda self, k: {"p_eye": sig, "gz": np.ones_like(t)}[k]})()
    st = OCPSettings(signal="p_eye", min_mmHg=21.0)
    inc = local_backoff(tr, resim, st, np.ones(N * d, dtype=bool)).reshape(N, d)
    assert np.allclose(inc[4:7], 2.1)  # the interval and its neighbours: shortfall + 0.1
    assert np.all(inc[:4] == 0) and np.all(inc[7:] == 0)


@pytest.mark.slow
@pytest.mark.xfail(reason="measured on the model of this session (cardiopulmonary reflex, leg-vein wall group): "
                          "multiple shooting 42 329.6 against collocation 41 417.8 kPa^2 s on 20 intervals (2.2 %), "
                          "both Solve_Succeeded; a different local optimum or a transcription difference, not yet "
                          "found (issue 25 builds on this comparison)")
def test_multiple_shooting_agrees_with_collocation():
    """Both transcriptions discretise with the same Radau IIA method on the same mesh and
    constrain the same points, so their optima are the same discrete solution: objectives
    agree to IPOPT's tolerance (1e-6 on an O(1) scaled objective; we allow 1e-4 relative
    for the different conditioning of the two NLPs) and the schedules to 0.1 kPa (of
    ~40 kPa peaks). Without the local back-off: it answers the re-simulation, not the
    transcription, and on 20 intervals its re-solve of the multiple-shooting NLP (5.6 s an
    iteration) ran into IPOPT's iteration limit (a re-simulated margin of -2.7 mmHg)."""
    from antig.ocp.design import ProtectionOCP

    res = {}
    for tr in ("collocation", "multiple-shooting"):
        op = load_optimization_problem(ROR, overrides={"solver.transcription": tr, "solver.intervals": 20,
                                                       "solver.max_iter": 200})
        res[tr] = ProtectionOCP(op).solve(backoff=False)
        assert res[tr].status == "optimal"
    a, b = res["multiple-shooting"], res["collocation"]
    assert a.solver["n_variables"] < b.solver["n_variables"] / 3
    assert abs(a.objective - b.objective) < 1e-4 * b.objective
    for bl in a.commands_kPa:
        assert np.abs(a.commands_kPa[bl] - b.commands_kPa[bl]).max() < 0.1


def test_variant_rest_state_at_softer_veins_is_steady():
    """Re-solve parameters: the resting state at walls.veins.B x 0.9 is found (Newton from
    the nominal rest state) and is a steady state of the variant model. Regression: Newton
    from the generic guess failed there (residual 18). (A model FILE with that B gives a
    slightly different state, because a fresh build also moves the myogenic reference
    pressures, which variant_dae keeps at the nominal model's: docs/optimisation.md.)"""
    import casadi as ca

    from antig.model import load_model
    from antig.model.dae import build_dae
    from antig.model.variants import variant_dae

    nominal = build_dae(load_model("reference-adult"))
    b0 = float(nominal.p_values[nominal.index("p", "walls.veins.B")])
    variant = variant_dae(nominal, {"walls.veins.B": 0.9 * b0})
    f = ca.Function("f", [nominal.t, nominal.x, nominal.z, nominal.u, nominal.p], [nominal.ode, nominal.alg])
    ode, alg = f(0.0, variant.x_rest, variant.z_rest, nominal.u_rest(), variant.p_values)
    # 1e-8: Newton's tolerance 1e-10 on the scaled residual, volumes of ~1e3 mL
    assert np.abs(np.array(ode)).max() < 1e-8 and np.abs(np.array(alg)).max() < 1e-8
    assert not np.allclose(variant.x_rest, nominal.x_rest, rtol=1e-3)  # it did move


def _fake_homotopy(monkeypatch, converges_from_mmHg):
    """ProtectionOCP._valve_homotopy on a stub whose IPOPT converges iff the valve width
    is >= ``converges_from_mmHg``; returns (final width, attempted widths, statuses)."""
    from types import SimpleNamespace

    import antig.ocp.design as solve_mod

    monkeypatch.setattr(solve_mod, "variant_dae", lambda dae, params: SimpleNamespace(
        p_values=np.array([params["valves.width"], 7.0]), x_rest=np.zeros(1)))
    calls = []

    class Stub:
        transcription = SimpleNamespace(ix_p_model=np.arange(2), ix_p_x0=np.arange(2, 3), J_ref=1.0)

        def _say(self, *a):
            pass

        def solver_function(self, warm, max_iter=None):
            return (warm, max_iter)

        def call_solver(self, S, tr, P, lbg, ubg, *start):
            width = float(P[0])
            calls.append((width, S, len(start), float(start[0][0])))
            ok = width >= converges_from_mmHg - 1e-12
            sol = {"w": np.full(3, width), "lam_g": np.zeros(1), "lam_x": np.zeros(3), "f": width}
            st = {"return_status": "Solve_Succeeded" if ok else "Maximum_Iterations_Exceeded",
                  "iter_count": 10, "cpu_s": 0.0}
            return sol, st, 0.0

    dae = SimpleNamespace(p_values=np.array([0.5, 7.0]), index=lambda kind, name: 0)
    sol, stats, _, P, steps = solve_mod.ProtectionOCP._valve_homotopy(Stub(), dae, np.zeros(3), None, None, np.zeros(3))
    return sol, P, calls, steps


def test_valve_homotopy_reaches_the_model_width(monkeypatch):
    from antig.ocp.design import HOMOTOPY_FACTOR, HOMOTOPY_START, HOMOTOPY_STEP_MAX_ITER

    sol, P, calls, steps = _fake_homotopy(monkeypatch, 0.0)
    widths = [c[0] for c in calls]
    assert widths[0] == pytest.approx(HOMOTOPY_START * 0.5)
    # geometric steps, the last one exactly at the model's width
    assert all(b == pytest.approx(max(a * HOMOTOPY_FACTOR, 0.5)) for a, b in zip(widths, widths[1:]))
    assert widths[-1] == 0.5 and P[0] == 0.5 and sol["f"] == 0.5
    # the first step is cold (default iteration limit), the others warm and capped
    assert calls[0][1] == (False, None) and calls[0][2] == 1
    assert all(c[1] == (True, HOMOTOPY_STEP_MAX_ITER) and c[2] == 3 for c in calls[1:])
    assert [s["valve_width_mmHg"] for s in steps] == widths


def test_valve_homotopy_stops_at_the_narrowest_width_that_converges(monkeypatch):
    from antig.ocp.design import HOMOTOPY_FACTOR

    sol, P, calls, steps = _fake_homotopy(monkeypatch, 0.8)
    final = P[0]
    assert sol["f"] == final and final >= 0.8  # a converged solution, at its own width
    failed = [s["valve_width_mmHg"] for s in steps if s["return_status"] != "Solve_Succeeded"]
    assert failed and all(w < 0.8 for w in failed)
    # the retries get within one homotopy factor of where convergence stops
    assert final * HOMOTOPY_FACTOR < 0.8
    # every warm step starts from the last CONVERGED solution (never from a failed one)
    last_ok = None
    for c, s in zip(calls, steps):
        if last_ok is not None:
            assert c[3] == last_ok
        if s["return_status"] == "Solve_Succeeded":
            last_ok = c[0]
    assert last_ok == final

    sol, P, calls, steps = _fake_homotopy(monkeypatch, 5.0)  # not even the widest converges
    assert P is None and len(calls) == 1


def test_auto_homotopy_after_a_failed_cold_solve():
    """``[solver] homotopy = "auto"``: a cold solve that fails (here: a 1-iteration cap)
    is followed by the valve-width homotopy, whose steps the result records after the
    failed direct attempt; nothing raises, and the status says the solve failed."""
    from antig.ocp.design import HOMOTOPY_START, ProtectionOCP

    op = load_optimization_problem(ROR, 10, overrides={"solver.max_iter": 1})
    assert op.settings.homotopy == "auto"
    res = ProtectionOCP(op).solve(backoff=False)
    steps = res.solver["homotopy"]
    assert steps[0]["valve_width_mmHg"] == 0.5 and steps[0]["return_status"] == "Maximum_Iterations_Exceeded"
    assert steps[1]["valve_width_mmHg"] == pytest.approx(HOMOTOPY_START * 0.5)
    assert len(steps) == 2  # the widest step failed too: the homotopy stops there
    assert res.status != "optimal" and res.solver["iterations"] == 2
    assert all(set(s) == {"valve_width_mmHg", "return_status", "iterations", "objective"} for s in steps)


@pytest.mark.parametrize("old, new, key", [
    ('description = "', 'description = 2026-12-22\nnote = "', "description"),   # a TOML date
    ('[suit]', '[suit]\nextra = { a = 1 }', "extra"),                           # an inline table
    (None, '\n[suit.nested]\na = 1\n', "nested"),                                 # a nested table
])
def test_problem_is_read_once_without_a_toml_round_trip(tmp_path, old, new, key):
    """The optimisation loader validates the parsed table itself: values that a TOML writer
    could not write back (dates, inline or nested tables) are refused as bad input."""
    text = ROR.read_text()
    assert old is None or old in text
    p = tmp_path / "odd.toml"
    p.write_text(text + new if old is None else text.replace(old, new, 1))
    with pytest.raises(ProblemFileError, match=key) as exc:
        load_optimization_problem(p)
    assert str(p) in str(exc.value)
