"""Maneuver limits ([maneuver]): schema, G-as-decision transcription, its derivatives, the shipped problems."""

import json
from pathlib import Path

import numpy as np
import pytest

from antig.cli import main
from antig.ocp.maneuver import ManeuverSettings, time_above_s
from antig.ocp.constraint import margin
from antig.ocp.design import solve
from antig.ocp.settings import load_optimization_problem
from antig.problem import ProblemFileError
from antig.profiles import rapid_onset
from antig.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
ONSET = ROOT / "problems" / "max-onset.toml"
PLATEAU = ROOT / "problems" / "max-plateau.toml"


# ------------------------------------------------------------------------- schema
def test_shipped_problems_load():
    on = load_optimization_problem(ONSET)
    assert isinstance(on.maneuver, ManeuverSettings)
    assert on.maneuver.kind == "integral" and on.maneuver.suit == "given" and on.maneuver.level_g == 3.4
    assert on.problem.suit == "standard"
    pl = load_optimization_problem(PLATEAU)
    assert pl.maneuver.kind == "plateau" and pl.maneuver.hold_to_s > pl.maneuver.hold_from_s


def _edit(text, section, old, new):
    """Replace ``old`` (a whole line) inside ``[section]`` (or add ``new`` when old is None)."""
    head = f"[{section}]\n"
    assert head in text
    if old is None:
        return text.replace(head, head + new + "\n")
    i = text.index(head)
    j = text.index(old, i)
    return text[:j] + new + text[j + len(old):]


BAD = [
    # (file, section, old line, new line, words the message must contain)
    (ONSET, "maneuver", None, "bogus_g = 1.0", ["[maneuver]", "bogus_g"]),
    (ONSET, "maneuver", 'kind = "integral"', 'kind = "fastest"', ["[maneuver]", "'kind'", "fastest"]),
    (ONSET, "maneuver", 'kind = "integral"', 'kind = "time-above"\nsmooth_g = 0.0', ["'smooth_g'", "out of range"]),
    (ONSET, "maneuver", "max_onset_g_per_s = 6.0", "max_onset_g_per_s = -1.0", ["'max_onset_g_per_s'", "-1.0"]),
    (ONSET, "maneuver", "level_g = 3.4 ", 'level_g = "3.4"', ["'level_g'", "expected a number"]),
    (ONSET, "maneuver", 'kind = "integral"\nlevel_g = 3.4', 'kind = "time-above"', ["'level_g'", "missing"]),
    (ONSET, "maneuver", "max_g = 3.5", "max_g = 0.5", ["'max_g'"]),
    (ONSET, "maneuver", 'suit = "given"', 'suit = "co-optimise"', ["'suit'", "optimize"]),
    (ONSET, "maneuver", 'suit = "given"', 'suit = "sometimes"', ["'suit'", "sometimes"]),
    (ONSET, "constraint", "from_s = 0.0", "above_g = 2.0", ["'above_g'"]),
    (PLATEAU, "maneuver", "hold_to_s = 24.0", "hold_to_s = 2.0", ["'hold_to_s'"]),
    (PLATEAU, "maneuver", None, "smooth_g = 0.2", ["'smooth_g'", "time-above"]),
    (PLATEAU, "maneuver", None, "level_g = 30.0", ["'level_g'", "out of range"]),
    (PLATEAU, "maneuver", "max_offset_g_per_s = 1.0", "max_offset_g_per_s = 0", ["'max_offset_g_per_s'"]),
]


@pytest.mark.parametrize("src,section,old,new,words", BAD, ids=[f"{b[0].stem}-{b[3] or b[2]}" for b in BAD])
def test_bad_maneuver_sections(tmp_path, capsys, src, section, old, new, words):
    p = tmp_path / "bad.toml"
    p.write_text(_edit(src.read_text(), section, old, new))
    with pytest.raises(ProblemFileError) as exc:
        load_optimization_problem(p)
    msg = str(exc.value)
    assert str(p) in msg and "\n" not in msg
    for w in words:
        assert w in msg
    assert main(["solve", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and words[0] in err


def test_objective_section_refused(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(ONSET.read_text() + '\n[objective]\nkind = "effort"\n')
    with pytest.raises(ProblemFileError, match=r"\[objective\]"):
        load_optimization_problem(p)


def test_time_above_closed_form():
    # trapezoid 1 -> 5 G in 2 s, 3 s at 5 G, back to 1 G in 4 s: above 3 G for
    # 1 s (second half of the onset) + 3 s + 2 s (first half of the offset) = 6 s
    t = np.array([0.0, 2.0, 5.0, 9.0])
    g = np.array([1.0, 5.0, 5.0, 1.0])
    assert time_above_s(t, g, 3.0) == pytest.approx(6.0, abs=1e-12)
    tf = np.linspace(0, 9, 9001)
    assert time_above_s(tf, np.interp(tf, t, g), 3.0) == pytest.approx(6.0, abs=1e-9)
    assert time_above_s(t, g, 6.0) == 0.0


# ------------------------------------------- toy maneuver with a closed-form optimum
TOY = """
schema = "antig-problem/1"
name = "toy-integral"
model = "reference-adult"
[profile]
kind = "plateau"
g = 1.0
duration_s = 4.0
[suit]
schedule = "standard"
[maneuver]
kind = "integral"
min_g = 1.0
max_g = 3.0
max_onset_g_per_s = 1.0
max_offset_g_per_s = 1.0
smoothness = 0.0
[constraint]
signal = "p_eye"
min_mmHg = -500.0
[solver]
intervals = 8
[simulation]
t_end_s = 4.0
"""


def test_toy_integral_closed_form(tmp_path):
    # with a constraint that never binds, the most G over 4 s from 1 G at <= 1 G/s with
    # G <= 3 is the ramp 1 + t to 3 G at 2 s, then 3 G: integral 4 + 6 = 10 G s. The
    # trapezoid of piecewise-linear knots is exact, and the grid (h = 0.5 s) holds the
    # corner at 2 s, so the NLP must reach it to IPOPT's tolerance (1e-6 relative).
    # Through the CLI (antig solve), reading result.json and profile.csv.
    p = tmp_path / "toy.toml"
    p.write_text(TOY)
    out = tmp_path / "out"
    assert main(["solve", str(p), "--out", str(out)]) == 0
    result = json.loads((out / "result.json").read_text())
    mv = result["maneuver"]
    assert result["status"] == "optimal" and mv["kind"] == "integral"
    sv = result["solver"]  # the timings are numbers (total_time_s was null until 2026-12-15)
    assert sv["total_time_s"] >= sv["build_time_s"] > 0 and sv["valve_width_mmHg"] == 0.5
    assert mv["objective"] == pytest.approx(10.0, rel=1e-5)
    t, knots = np.array(mv["t_knots_s"]), np.array(mv["g_knots"])
    assert np.allclose(knots, np.minimum(1.0 + t, 3.0), atol=1e-5)
    # the integral of the re-simulated (corner-smoothed) profile: the same to 1e-3 G s
    # (two 25-ms corners)
    assert mv["integral_g_s"] == pytest.approx(10.0, abs=1e-2)
    assert mv["max_onset_g_per_s"] <= 1.0 + 1e-6 and mv["peak_g"] <= 3.0 + 1e-3
    prof = np.loadtxt(out / "profile.csv", delimiter=",", skiprows=1)
    assert np.allclose(prof[:, 0], t) and np.allclose(prof[:, 1], knots)


@pytest.mark.slow
def test_toy_cooptimised_suit(tmp_path):
    # the toy with the suit co-optimised: the pressure constraint never binds, so G keeps
    # its closed form; the commands are decisions within the [suit] bounds and rate limit
    # (the 1e-3 effort tie-breaker costs only ~2e-6 for a few kPa here, IPOPT's
    # tolerance, so their values are not pinned down)
    text = TOY.replace('[suit]\nschedule = "standard"', '[suit]\nschedule = "optimize"\nmax_psi = 10.0\ncausal = false')
    text = text.replace("smoothness = 0.0", 'smoothness = 0.0\nsuit = "co-optimise"')
    p = tmp_path / "toy.toml"
    p.write_text(text)
    res = solve(p)
    assert res.status == "optimal" and res.problem.maneuver.suit == "co-optimise"
    assert res.objective == pytest.approx(10.0, rel=1e-5)
    st = res.problem.settings
    for v in res.commands_kPa.values():
        assert v.min() >= -1e-8 and v.max() <= st.max_kPa + 1e-8
        assert np.max(np.abs(np.diff(v) / np.diff(res.t_knots))) <= st.rate_limit_kPa_per_s * (1 + 1e-6)
    assert res.schedule.source == "optimised"
    assert res.maneuver["max_onset_g_per_s"] <= 1.0 + 1e-6


def test_cooptimised_suit_must_say_it_is_not_causal(tmp_path):
    """With G as a decision the causal bounds would depend on the G being chosen: the
    loader refuses a co-optimised suit unless the file sets [suit] causal = false."""
    text = TOY.replace('[suit]\nschedule = "standard"', '[suit]\nschedule = "optimize"\nmax_psi = 10.0')
    text = text.replace("smoothness = 0.0", 'smoothness = 0.0\nsuit = "co-optimise"')
    p = tmp_path / "toy.toml"
    p.write_text(text)
    with pytest.raises(ProblemFileError, match="causal = false"):
        load_optimization_problem(p)


@pytest.mark.slow
def test_toy_time_above(tmp_path):
    # most time above 2 G in 4 s from 1 G at <= 1 G/s: full onset rate, 2 G at 1 s, then
    # stay above: 3 s. The NLP maximises a logistic step of width 0.02 G, so G rises a
    # little above 2 G (where the step is ~1) and the exact time above, measured on the
    # re-simulated profile, is 3 s less the time to climb that little: within 0.1 s
    # (0.1 G of extra climb at 1 G/s). The guess (the [profile]) ramps at 0.5 G/s.
    text = (TOY.replace('kind = "integral"', 'kind = "time-above"\nlevel_g = 2.0\nsmooth_g = 0.02')
            .replace('kind = "plateau"\ng = 1.0\nduration_s = 4.0',
                     'kind = "rapid-onset"\npeak_g = 3.0\nrate_g_per_s = 0.5\nlead_s = 0.0\nhold_s = 4.0'))
    p = tmp_path / "toy.toml"
    p.write_text(text)
    res = solve(p)
    assert res.status == "optimal"
    assert res.maneuver["time_above_s"] == pytest.approx(3.0, abs=0.1)
    assert res.objective == pytest.approx(3.0, abs=0.1)  # the smooth count of seconds
    assert res.maneuver["max_onset_g_per_s"] <= 1.0 + 1e-6


# ------------------------------------- structured derivatives of the maneuver NLPs
DERIV_VARIANTS = {
    "integral": {},
    "time-above": {'kind = "integral"': 'kind = "time-above"\nlevel_g = 2.0\nsmooth_g = 0.05',
                   "smoothness = 0.0": "smoothness = 0.01"},
    "plateau": {'kind = "integral"': 'kind = "plateau"\nhold_from_s = 2.0\nhold_to_s = 4.0',
                "smoothness = 0.0": "smoothness = 0.01"},
    "co-optimise": {'[suit]\nschedule = "standard"': '[suit]\nschedule = "optimize"\nmax_psi = 10.0\ncausal = false',
                    "smoothness = 0.0": 'smoothness = 0.0\nsuit = "co-optimise"'},
}


@pytest.mark.parametrize("variant", list(DERIV_VARIANTS))
def test_structured_derivatives_exact(tmp_path, dae, variant):
    # the maneuver's objective terms and rows (Transcription.add_terms) keep collocate's
    # structured derivatives exact: they agree with CasADi's automatic derivatives of the
    # same NLP graph to rounding (as tests/test_derivatives.py), at a random point with G
    # near level_g (where the logistic step of time-above curves), also for the objective
    # alone (lam_g = 0)
    import casadi as ca
    import scipy.sparse as sp

    from antig.ocp.maneuver import build_maneuver_transcription

    text = TOY
    for old, new in DERIV_VARIANTS[variant].items():
        text = text.replace(old, new)
    p = tmp_path / "toy.toml"
    p.write_text(text)
    op = load_optimization_problem(p)
    mt = build_maneuver_transcription(dae, op.settings, op.maneuver, op.problem.suit, 0.0, op.problem.t_end_s)
    tr = mt.tr
    rng = np.random.default_rng(0)
    w = np.minimum(np.maximum(rng.uniform(0.6, 1.4, tr.n_w), tr.lbx), tr.ubx)
    w[mt.ix_g[1:]] = (2.0 + 0.05 * rng.normal(size=mt.ix_g.size - 1)) / tr.c_scale[-1]
    P = tr.p_default
    x, pp = tr.nlp["x"], tr.nlp["p"]
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", tr.n_g)
    L = lf * tr.nlp["f"] + ca.dot(lg, tr.nlp["g"])
    auto = ca.Function("auto", [x, pp, lf, lg], [tr.nlp["g"], ca.jacobian(tr.nlp["g"], x),
                                                 ca.triu(ca.hessian(L, x)[0]), ca.gradient(tr.nlp["f"], x)])
    o = tr.derivative_options("structured")
    for lam_g in (rng.normal(size=tr.n_g), np.zeros(tr.n_g)):
        g_a, J_a, H_a, gf_a = auto(w, P, 0.7, lam_g)
        g_s, J_s = o["jac_g"](w, P)
        H_s = sp.csc_matrix(o["hess_lag"](w, P, 0.7, lam_g).sparse())
        gf_s = np.array(o["grad_f"](w, P)[1]).ravel()
        J_a, H_a, J_s = sp.csc_matrix(J_a.sparse()), sp.csc_matrix(H_a.sparse()), sp.csc_matrix(J_s.sparse())
        g_a, gf_a = np.array(g_a).ravel(), np.array(gf_a).ravel()
        assert np.max(np.abs(np.array(g_s).ravel() - g_a)) <= 1e-10 * np.max(np.abs(g_a))
        assert abs(J_s - J_a).max() <= 1e-10 * abs(J_a).max()
        assert abs(H_s - H_a).max() <= 1e-10 * max(abs(H_a).max(), 1e-300)
        assert np.max(np.abs(gf_s - gf_a)) <= 1e-10 * max(np.max(np.abs(gf_a)), 1.0)
        assert sp.tril(H_s, -1).nnz == 0
    if variant == "time-above":  # the objective's own Hessian is there (and nonzero)
        assert abs(H_a).max() > 1.0


# ------------------------------------------------------ the shipped problems (slow)
def _onset_rate_respected(res):
    man = res.problem.maneuver
    prof = res.problem.problem.profile
    t = res.resim.t
    # the re-simulation flew the optimised profile: the knots' interpolant convolved with
    # a logistic kernel of width w, which at a corner where the slope changes by ds lies
    # w ln2 |ds| above (convex) or below (concave) the knot value (softplus(0) = ln 2);
    # neighbouring corners 0.2 s or more apart add softplus(-8) ~ 3e-4 of theirs: 10 %
    assert np.allclose(res.resim["gz"], prof(t), atol=1e-9)
    tk, gk = np.array(res.maneuver["t_knots_s"]), np.array(res.maneuver["g_knots"])
    ds = np.diff(np.concatenate([[0.0], np.diff(gk) / np.diff(tk), [0.0]]))
    bound = 1.1 * res.maneuver["profile_smooth_s"] * np.log(2.0) * np.abs(ds)
    # (+ 1e-8 G: a corner 0.4 s = 16 widths away still adds w |ds| e^-16 ~ 1e-9 G)
    assert np.all(np.abs(prof(tk) - gk) <= bound + 1e-8)
    # ... whose slope (sampled at 1 ms) stays within the rate limits (1e-6 G/s: rounding
    # of the linear constraints at IPOPT's tolerance)
    tf = np.linspace(t[0], t[-1], int((t[-1] - t[0]) / 1e-3) + 1)
    rate = prof.rate(tf)
    assert rate.max() <= man.max_onset_g_per_s * (1 + 1e-6)
    assert -rate.min() <= man.max_offset_g_per_s * (1 + 1e-6)
    # and the trajectory's own G is bounded as asked (5e-3 G: corner smoothing of 25 ms)
    assert res.resim["gz"].max() <= man.max_g + 5e-3


@pytest.mark.slow
def test_max_plateau(tmp_path):
    # 48 intervals (0.5 s; the file: 96) keep the test to ~1 min: the checks below are
    # relative to this solution
    res = solve(PLATEAU, intervals=48)
    assert res.status == "optimal"
    assert res.min_margin_mmHg >= -0.5
    _onset_rate_respected(res)
    plateau = res.maneuver["plateau_g"]
    # independent check: bisection on the plateau G of the rapid-onset family (at the
    # onset limit, reaching the plateau at hold_from_s) with plain simulations of the
    # standard valve. That family is admissible, so the optimum cannot be lower (to
    # 0.05 G = the 0.5-mmHg re-simulation tolerance over the ~18 mmHg/G slope of the
    # margin near the limit, + the 0.005-G bisection resolution). It can be higher: with
    # the cardiopulmonary reflex a slower, earlier onset lets the reflexes act before the
    # plateau (gradual-onset tolerance lies above rapid), and the optimum found does that
    # (5.40 against the family's 4.91 G at 48 intervals).
    op = res.problem
    man, st, prob = op.maneuver, op.settings, op.problem
    from antig.model.dae import build_dae

    dae = build_dae(prob.model, "beat-averaged")

    def plain_margin(g):
        pr = rapid_onset(peak_g=g, rate_g_per_s=man.max_onset_g_per_s, hold_s=prob.t_end_s,
                         lead_s=man.hold_from_s - (g - 1.0) / man.max_onset_g_per_s)
        return margin(simulate(dae, pr, suit="standard", t_end=prob.t_end_s, dt=0.01), st)[0]

    lo, hi = 1.5, 6.0
    assert plain_margin(lo) > 0 > plain_margin(hi)
    while hi - lo > 0.005:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if plain_margin(mid) >= 0 else (lo, mid)
    assert plateau >= lo - 0.05
    # and the optimum is at the edge: its own G profile with 0.1 G more on the plateau
    # (the excess over 1 G scaled) loses vision in a plain simulation
    from antig.profiles import GProfile

    tk, gk = np.array(res.maneuver["t_knots_s"]), np.array(res.maneuver["g_knots"])
    higher = GProfile(tk, 1.0 + (gk - 1.0) * (plateau + 0.1 - 1.0) / (plateau - 1.0), smooth_s=0.025)
    assert margin(simulate(dae, higher, suit="standard", t_end=prob.t_end_s, dt=0.01), st)[0] < -0.5


@pytest.mark.slow
def test_max_onset(tmp_path):
    res = solve(ONSET, intervals=50)  # 0.4 s (the file: 100), for speed
    _exported_simulation_agrees(res, tmp_path)
    assert res.status == "optimal"
    assert res.min_margin_mmHg >= -0.5
    _onset_rate_respected(res)
    op = res.problem
    man, st, prob = op.maneuver, op.settings, op.problem
    from antig.model.dae import build_dae
    from antig.profiles import GProfile

    dae = build_dae(prob.model, "beat-averaged")
    T = prob.t_end_s

    def plain(profile):
        r = simulate(dae, profile, suit="standard", t_end=T, dt=0.01)
        return margin(r, st)[0], float(np.trapezoid(r["gz"], r.t))

    # 1. the optimum is at the edge: the same profile flown 10 % faster (G(1.1 t), then
    #    held) loses vision in a plain simulation
    tk, gk = np.array(res.maneuver["t_knots_s"]), np.array(res.maneuver["g_knots"])
    faster = GProfile(tk, np.interp(np.minimum(tk * 1.1, T), tk, gk), smooth_s=0.025)
    assert plain(faster)[0] < -0.5
    # 2. optimality against an independent admissible family: the fastest constant-rate
    #    onset to max_g that keeps the margin (bisection on the rate with plain
    #    simulations) flies less G s than the optimum (up to 0.5 %: the optimum's own
    #    0.5-mmHg re-simulation tolerance)
    def ramp(rate):
        return rapid_onset(peak_g=man.max_g, rate_g_per_s=rate, hold_s=T, lead_s=0.0)

    lo, hi = 0.05, man.max_onset_g_per_s
    assert plain(ramp(lo))[0] > 0 > plain(ramp(hi))[0]
    while hi / lo > 1.01:
        mid = (lo * hi) ** 0.5
        lo, hi = (mid, hi) if plain(ramp(mid))[0] >= 0 else (lo, mid)
    assert plain(ramp(lo))[1] <= res.maneuver["integral_g_s"] * 1.005
    # and the optimum reaches 3.4 G sooner than that ramp does
    t_ramp = (res.maneuver["level_g"] - 1.0) / lo
    assert T - res.maneuver["time_above_s"] < t_ramp


def _exported_simulation_agrees(res, tmp_path):
    """result.json carries the maneuver summary; the exported simulate.toml flies the
    optimal profile with the given suit: the CLI re-simulation gives the solver's margin
    (0.1 mmHg: the same integrator and grid)."""
    import csv

    from antig.ocp.export import write_result

    out = tmp_path / "out"
    write_result(res, out)
    result = json.loads((out / "result.json").read_text())
    mv = result["maneuver"]
    for key in ("peak_g", "max_onset_g_per_s", "time_above_s", "integral_g_s", "g_knots", "t_knots_s"):
        assert key in mv
    assert mv["max_onset_g_per_s"] <= mv["onset_limit_g_per_s"] * (1 + 1e-6)
    sim = tmp_path / "sim"
    assert main(["simulate", str(out / "simulate.toml"), "--out", str(sim)]) == 0
    with (sim / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    t_s = np.array([float(r["t_s"]) for r in rows])
    p_eye = np.array([float(r["p_eye_mmHg"]) for r in rows])
    st = res.problem.settings
    act = t_s >= (st.from_s or 0.0) - 1e-9
    assert abs((p_eye[act].min() - st.min_mmHg) - result["constraint"]["min_margin_mmHg"]) < 0.1
