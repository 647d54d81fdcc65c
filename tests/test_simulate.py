"""Simulation of the circulation DAE (antig.simulate): conservation, rest, suit effect,
baroreflex timing, fidelity agreement, suit schedules, trajectory columns.

Physics and contracts only: the numbers of the current calibration are not asserted.
"""

import csv
import json
import math

import numpy as np
import pytest

from antig import profiles
from antig.simulate import SuitSchedule, column_name, read_suit_csv, simulate

MODEL = "reference-adult"

#: 1 kPa in mmHg, from the definition 1 mmHg = 133.322387415 Pa (independent of antig.units)
MMHG_PER_KPA = 1000.0 / 133.322387415


def _window(r, t0, t1):
    return (r.t >= t0 - 1e-9) & (r.t <= t1 + 1e-9)


# ------------------------------------------------------------------------ conservation
@pytest.fixture(scope="module")
def sacm_run(dae):
    prof = profiles.simulated_aerial_combat(cycles=7)  # 119 s, 15 G changes at 6 G/s
    assert prof.duration >= 115.0
    return simulate(dae, prof, suit="standard", pressure_breathing=True, t_end=120.0, dt=0.1)


def test_volume_conserved_over_120_s(sacm_run, dae, spec):
    r = sacm_run
    assert r.t[-1] == pytest.approx(120.0)
    assert r["gz"].max() > 6.9 and r["suit_abdomen_kPa"].max() > 100.0 / MMHG_PER_KPA  # G changes, suit acts
    s = r.summary()
    # 1e-9 relative: the bound; the volume derivatives cancel exactly, so only the
    # integrator's rounding (~1e-15) accumulates
    assert s["blood_volume_drift_rel"] < 1e-9
    cv = r["circulating_volume"]
    assert np.abs(cv - cv[0]).max() <= 1e-9 * cv[0]
    # circulating_volume is the sum of the compartment volume states (independent sum)
    iv = [k for k, n in enumerate(dae.x_names) if n.startswith("V_")]
    np.testing.assert_allclose(cv, r.x[:, iv].sum(axis=1), rtol=1e-12)
    # and it starts at the model's blood volume less the (algebraic) mean LV volume
    assert cv[0] + r["V_lv"][0] == pytest.approx(spec.blood_volume, rel=1e-9)
    # while the leg veins really fill and empty (not a trivially frozen run)
    assert np.ptp(r["V_ven_calf"]) > 1.0


def test_pulsatile_blood_volume_conserved(pulsatile, spec):
    """Pulsatile: the ventricle is a state, so the total blood_volume is conserved too."""
    prof = profiles.rapid_onset(5.0, hold_s=5.0)
    r = simulate(pulsatile, prof, suit="standard", dt=0.01, warmup_s=2.0)
    bv = r["blood_volume"]
    # 1e-9 relative: as above (exact cancellation, rounding only)
    assert np.abs(bv - spec.blood_volume).max() <= 1e-9 * spec.blood_volume
    assert r.summary()["blood_volume_drift_rel"] < 1e-9
    assert np.ptp(r["V_lv"]) > 10.0  # it beats


# ------------------------------------------------------------------------ rest
def test_1g_plateau_stays_at_rest(dae):
    r = simulate(dae, profiles.plateau(1.0, 30.0), suit="standard", t_end=30.0, dt=0.5)
    assert r.t[-1] == pytest.approx(30.0)
    for name, v in r.outputs.items():
        assert np.all(np.isfinite(v)), name
        # 1e-6 relative (the bound; the rest state is steady to 1e-10 and the
        # integrator's tolerance is 1e-8); outputs that are zero at rest (suit, pbg) get
        # a 1e-6 absolute floor in their unit
        tol = 1e-6 * max(abs(v[0]), 1.0)
        assert np.abs(v - v[0]).max() <= tol, (name, v[0], np.abs(v - v[0]).max())
    # the standard valve does not inflate at 1 G
    for b in dae.spec.suit.bladders:
        assert np.abs(r[f"suit_{b}_kPa"]).max() < 1e-6


# ------------------------------------------------------------------------ suit effect
def test_suit_raises_eye_level_pressure_at_4g(dae):
    prof = profiles.rapid_onset(4.0, hold_s=15.0)
    t_k, g_k = prof.knots
    t_on, t_off = t_k[2], t_k[3]  # plateau corners
    assert g_k[2] == g_k[3] == 4.0
    runs = {s: simulate(dae, prof, suit=s, dt=0.05) for s in ("none", "standard")}
    m = _window(runs["none"], t_on, t_off)
    eye = {s: r["p_eye"][m] for s, r in runs.items()}
    # the suit inflates on the plateau and not before the onset
    gain_kpa_per_g = dae.spec.suit.valve_gain / MMHG_PER_KPA  # the model's valve gain is in mmHg/G
    assert runs["standard"]["suit_abdomen_kPa"][m][-1] > 0.5 * gain_kpa_per_g * (4.0 - dae.spec.suit.valve_start)
    before = runs["none"].t < t_k[1]
    np.testing.assert_allclose(runs["standard"]["p_eye"][before], runs["none"]["p_eye"][before],
                               rtol=1e-6)  # identical inputs before the onset (1e-6: tolerances)
    # strictly higher: no tolerance needed for an inequality
    assert eye["standard"].min() > eye["none"].min()
    assert eye["standard"][-1] > eye["none"][-1]
    # and G lowers eye-level pressure without a suit (hydrostatics): the plateau is below rest
    assert eye["none"].max() < runs["none"]["p_eye"][0]


# ------------------------------------------------------------------------ baroreflex
def test_baroreflex_onset_timing(dae, spec):
    prof = profiles.rapid_onset(3.0, hold_s=60.0)
    t_k, _ = prof.knots
    t_onset = t_k[1]  # G starts rising
    t_end_hold = t_k[3]
    r = simulate(dae, prof, suit="none", t_end=t_end_hold, dt=0.02)
    tt = r.t - t_onset
    for name in ("hr", "resistance"):
        rest = spec.reflex.effectors[name].rest
        v = r[name]
        final = v[-1]
        change = final - rest
        # a sustained +Gz lowers the sensed pressure: heart rate and resistance rise
        assert change > 0.05 * rest, name
        # delay: within 2 % of rest for the first half of the shortest delay of the
        # effector's paths (heart rate has a fast vagal path; an Erlang chain of mean D
        # passes only a few per cent of a step by D/2, and the lag after it less)
        eff_spec = spec.reflex.effectors[name]
        shortest = min(eff_spec.delay, eff_spec.vagal_delay) if eff_spec.vagal_fraction > 0 else eff_spec.delay
        early = tt <= 0.5 * shortest
        assert np.abs(v[early] - rest).max() <= 0.02 * rest, name
        # then moves by more than 20 % of its eventual change within 15 s
        k15 = np.searchsorted(tt, 15.0)
        assert np.abs(v[:k15 + 1] - rest).max() > 0.2 * abs(change), name

    eff = spec.reflex.effectors["resistance"]
    v = r["resistance"]
    change = v[-1] - eff.rest
    k10 = int(np.argmax(np.abs(v - eff.rest) >= 0.1 * abs(change)))
    assert abs(v[k10] - eff.rest) >= 0.1 * abs(change)
    t10 = tt[k10]
    print(f"resistance effector: 10 % of its change {t10:.2f} s after the onset "
          f"(delay {eff.delay} s, time constant {eff.time_constant} s)")
    # a lag chain of total delay D followed by a first-order lag tau reaches 10 % of a
    # step after more than ~D/2 and (with the sensed pressure settling within seconds)
    # well before D + 3 tau, the time a pure delay + lag reaches 95 %
    assert 0.5 * eff.delay <= t10 <= eff.delay + 3 * eff.time_constant


# ------------------------------------------------------------------------ fidelities
FIDELITY_TOL_MMHG = 5.0

#: The test prints the measured differences (run with -s). Pulsatile minus beat-averaged,
#: mean over the last 5 s of the cycle averages (p_arch, p_eye and p_brain alike): 1 G
#: -1.56 mmHg; 5 G (GOR 0.1 G/s, 20 s at 5 G) no suit -1.14 mmHg, standard suit -1.14 mmHg.
#: (Before the cardiopulmonary reflex held the heart-level pressure, the relaxed 5-G case
#: drained the eye-level column below the neck waterfall and differed by +6.3 mmHg.)
FIDELITY_CASES = {
    "1G": (lambda: profiles.plateau(1.0, 20.0), "none"),
    "5G-no-suit": (lambda: profiles.gradual_onset(5.0, hold_s=21.0), "none"),
    "5G-standard-suit": (lambda: profiles.gradual_onset(5.0, hold_s=21.0), "standard"),
}


@pytest.mark.parametrize("case", [
    "1G",
    "5G-no-suit",
    "5G-standard-suit",
])
def test_fidelities_agree(case, dae, pulsatile):
    make, suit = FIDELITY_CASES[case]
    prof = make()
    t_k, g_k = prof.knots
    # end 1 s (40 smoothing widths) before the plateau's last corner, where G = peak to
    # ~exp(-40); for the constant 1-G profile this is its whole 20 s
    t_end = float(t_k[np.flatnonzero(g_k == g_k.max())[-1]])
    if g_k.min() != g_k.max():
        t_end -= 1.0
    runs = {d.fidelity: simulate(d, prof, suit=suit, t_end=t_end, dt=0.005) for d in (dae, pulsatile)}
    m = runs["pulsatile"].t >= t_end - 5.0
    assert runs["pulsatile"]["gz"][m].min() == pytest.approx(g_k.max(), abs=1e-6)
    diffs = {}
    for name in ("p_arch", "p_eye", "p_brain"):
        avg = {f: r.beat_average(name)[m] for f, r in runs.items()}
        diffs[name] = (avg["pulsatile"].mean() - avg["beat-averaged"].mean(),
                       np.abs(avg["pulsatile"] - avg["beat-averaged"]).max())
    print(f"{case}: pulsatile - beat-averaged (mean, max |pointwise|) over the last 5 s: "
          + ", ".join(f"{n} {a:+.2f} / {b:.2f} mmHg" for n, (a, b) in diffs.items()))
    # the pulsatile model beats: its instantaneous arch pressure swings over a cycle
    assert np.ptp(runs["pulsatile"]["p_arch"][m]) > 10.0
    # 5 mmHg: the acceptance bound for the design model against the pulsatile one
    for name, (mean_diff, _) in diffs.items():
        assert abs(mean_diff) <= FIDELITY_TOL_MMHG, (case, name, mean_diff)


# ------------------------------------------------------------------------ suit schedules
def _write(path, text):
    path.write_text(text)
    return path


RAMP_CSV = """t_s,suit_abdomen_cmd_kPa,suit_thigh_cmd_kPa,suit_calf_cmd_kPa
0,0,0,0
2,0,0,0
4,20,30,40
40,20,30,40
"""


def test_suit_csv_roundtrip_and_simulation(tmp_path, dae, spec):
    path = _write(tmp_path / "ramp.csv", RAMP_CSV)
    sched = read_suit_csv(path, tuple(spec.suit.bladders))
    assert isinstance(sched, SuitSchedule)
    assert set(sched.bladders_kPa) == {"abdomen", "thigh", "calf"}
    assert str(path) in sched.source
    for b, kpa in (("abdomen", 20.0), ("thigh", 30.0), ("calf", 40.0)):
        # far from the corners (>= 1 s = 40 smoothing widths) the smoothed schedule is the
        # piecewise-linear one to ~exp(-40): 1e-9 relative; in kPa, as in the file
        assert float(sched.bladders_kPa[b](20.0)) == pytest.approx(kpa, rel=1e-9)
        assert float(sched.bladders_kPa[b](3.0)) == pytest.approx(0.5 * kpa, rel=1e-9)
        assert abs(float(sched.bladders_kPa[b](1.0))) < 1e-9
        # the DAE's input is in mmHg
        assert float(sched.model_command(b)(20.0)) == pytest.approx(kpa * MMHG_PER_KPA, rel=1e-9)
    r = simulate(dae, profiles.rapid_onset(4.0, hold_s=20.0), suit=sched, t_end=25.0, dt=0.05)
    assert "schedule" in r.info["suit"]
    cols = dict(r.columns())
    k = np.searchsorted(r.t, 24.0)
    for b, kpa in (("abdomen", 20.0), ("thigh", 30.0), ("calf", 40.0)):
        # 20 s after the last change the bladder (lag 0.5 s, delay 0.2 s) holds its command:
        # 1e-6 relative covers the integrator tolerance
        assert r[f"suit_{b}_kPa"][k] == pytest.approx(kpa, rel=1e-6)
        assert cols[f"suit_{b}_kPa"][k] == pytest.approx(kpa, rel=1e-6)
        # 1 s (40 smoothing widths) before the schedule starts the bladders are empty (1e-6 kPa)
        assert np.abs(r[f"suit_{b}_kPa"][r.t < 1.0]).max() < 1e-6


def test_suit_csv_export_format_gz_and_psi(tmp_path, spec):
    """The format antig solve writes: t_s, gz, kPa columns, then the same in psi."""
    # 1 psi = 6.894757 kPa (NIST SP 811, 6.894757e3 Pa), typed here independently of units.py
    text = ("t_s,gz,suit_abdomen_cmd_kPa,suit_thigh_cmd_kPa,suit_abdomen_cmd_psi,suit_thigh_cmd_psi\n"
            "0,1,0,0,0,0\n10,7,34.473785,20.684271,5,3\n30,7,34.473785,20.684271,5,3\n")
    a = read_suit_csv(_write(tmp_path / "both.csv", text), tuple(spec.suit.bladders))
    psi_only = ("t_s,suit_abdomen_cmd_psi,suit_thigh_cmd_psi\n0,0,0\n10,5,3\n30,5,3\n")
    b = read_suit_csv(_write(tmp_path / "psi.csv", psi_only), tuple(spec.suit.bladders))
    kpa_per_psi = 6.894757
    for sched in (a, b):
        assert set(sched.bladders_kPa) == {"abdomen", "thigh"}
        # 10 s after the last corner (400 smoothing widths): the piecewise-linear value; 1e-6
        # relative covers the 7 digits typed above
        assert float(sched.bladders_kPa["abdomen"](20.0)) == pytest.approx(5 * kpa_per_psi, rel=1e-6)
        assert float(sched.bladders_kPa["thigh"](20.0)) == pytest.approx(3 * kpa_per_psi, rel=1e-6)


def test_zero_schedule_equals_no_suit(tmp_path, dae, spec):
    path = _write(tmp_path / "zero.csv", "t_s,suit_abdomen_cmd_kPa,suit_thigh_cmd_kPa\n0,0,0\n30,0,0\n")
    sched = read_suit_csv(path, tuple(spec.suit.bladders))
    prof = profiles.rapid_onset(5.0, hold_s=5.0)
    a = simulate(dae, prof, suit=sched, dt=0.1)
    b = simulate(dae, prof, suit="none", dt=0.1)
    # identical inputs (a missing bladder stays at zero): equal to rounding, 1e-12 relative
    for name in ("p_eye", "hr", "co", "V_ven_calf"):
        np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-12)


BAD_CSVS = {
    "bad header": ("time,suit_abdomen_kPa\n0,0\n1,1\n", 1),
    "column not suit_*_kPa": ("t_s,abdomen_psi\n0,0\n1,1\n", 1),
    "unknown bladder": ("t_s,suit_chest_cmd_kPa\n0,0\n1,1\n", 1),
    "non-increasing time": ("t_s,suit_thigh_cmd_kPa\n0,0\n2,1\n2,3\n", 4),
    "decreasing time": ("t_s,suit_thigh_cmd_kPa\n0,0\n2,1\n1,3\n", 4),
    "negative pressure": ("t_s,suit_thigh_cmd_kPa\n0,0\n1,-2\n2,3\n", 3),
    "non-numeric cell": ("t_s,suit_thigh_cmd_kPa\n0,0\n1,abc\n", 3),
    "ragged row": ("t_s,suit_thigh_cmd_kPa\n0,0\n1,2,3\n", 3),
    "kPa and psi disagree": ("t_s,gz,suit_thigh_cmd_kPa,suit_thigh_cmd_psi\n0,1,0,0\n1,2,6.894757,1.1\n", 3),
    "gz not first": ("t_s,suit_thigh_cmd_kPa,gz\n0,0,1\n1,1,2\n", 1),
    "duplicate column": ("t_s,suit_thigh_cmd_kPa,suit_thigh_cmd_kPa\n0,0,0\n1,1,1\n", 1),
}


@pytest.mark.parametrize("case", list(BAD_CSVS))
def test_bad_suit_csv_names_file_and_line(case, tmp_path, spec):
    text, line = BAD_CSVS[case]
    path = _write(tmp_path / "bad.csv", text)
    with pytest.raises(ValueError) as exc:
        read_suit_csv(path, tuple(spec.suit.bladders))
    msg = str(exc.value)
    assert str(path) in msg
    assert f"line {line}:" in msg, msg


def test_bad_suit_csv_line_number_counts_comment_lines(tmp_path, spec):
    path = _write(tmp_path / "commented.csv",
                  "# exported by antig solve\nt_s,suit_thigh_kPa\n0,0\n1,-2\n")
    with pytest.raises(ValueError) as exc:
        read_suit_csv(path, tuple(spec.suit.bladders))
    assert "line 4:" in str(exc.value), str(exc.value)


def test_missing_suit_csv(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        read_suit_csv(tmp_path / "nope.csv")


# ------------------------------------------------------------------------ columns, files
@pytest.fixture(scope="module")
def ror_run(dae):
    return simulate(dae, profiles.rapid_onset(7.0, hold_s=5.0), suit="standard", dt=0.05)


def test_columns(ror_run, spec):
    r = ror_run
    cols = r.columns()
    names = [c for c, _ in cols]
    assert names[:2] == ["t_s", "gz"]
    assert len(names) == len(set(names))
    for c, v in cols:
        assert len(v) == len(r.t), c
        assert np.all(np.isfinite(v)), c
    required = ["p_eye_mmHg", "p_arch_mmHg", "p_brain_mmHg", "p_carotid_mmHg", "hr_per_min",
                "co_L_per_min", "sv_mL", "V_ven_calf_mL", "suit_abdomen_kPa"]
    required += [f"V_{c}_mL" for c in spec.compartments] + [f"p_{c}_mmHg" for c in spec.compartments]
    required += [f"suit_{b}_kPa" for b in spec.suit.bladders]
    missing = sorted(set(required) - set(names))
    assert not missing
    d = dict(cols)
    np.testing.assert_array_equal(d["t_s"], r.t)
    np.testing.assert_array_equal(d["p_eye_mmHg"], r["p_eye"])
    # suit pressures in kPa: the column is the output of that name (the same array)
    for b in spec.suit.bladders:
        assert r.units[f"suit_{b}_kPa"] == "kPa"
        np.testing.assert_array_equal(d[f"suit_{b}_kPa"], r[f"suit_{b}_kPa"])
    assert d["suit_abdomen_kPa"].max() > 10.0  # the standard valve inflated at 7 G
    # every output has its column, named after its unit
    for name, unit in r.units.items():
        if name == "gz":
            continue
        assert column_name(name, unit) in d, name


def test_write(ror_run, tmp_path):
    files = ror_run.write(tmp_path / "out")
    traj, summ = files["trajectory"], files["summary"]
    with traj.open(newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header == [c for c, _ in ror_run.columns()]
    assert len(rows) - 1 == len(ror_run.t)
    assert {len(r) for r in rows} == {len(header)}
    data = np.array(rows[1:], dtype=float)
    k = header.index("p_eye_mmHg")
    # written with 10 significant digits: 1e-9 relative
    np.testing.assert_allclose(data[:, k], ror_run["p_eye"], rtol=1e-9, atol=1e-9)
    s = json.loads(summ.read_text())
    for key in ("min_p_eye_mmHg", "t_min_p_eye_s", "max_hr_per_min", "min_co_L_per_min"):
        assert math.isfinite(s[key]), key
    assert s["min_p_eye_mmHg"] == pytest.approx(ror_run["p_eye"].min(), rel=1e-12)
    assert s["t_min_p_eye_s"] == ror_run.t[np.argmin(ror_run["p_eye"])]
    assert s["max_hr_per_min"] == pytest.approx(ror_run["hr"].max(), rel=1e-12)
    assert s["min_co_L_per_min"] == pytest.approx(ror_run["co"].min(), rel=1e-12)
    # atomic write: no temporary files left behind
    assert sorted(p.name for p in traj.parent.iterdir()) == ["summary.json", "trajectory.csv"]


def test_simulate_rejects_bad_arguments(dae):
    prof = profiles.plateau(1.0, 5.0)
    with pytest.raises(ValueError, match="t_end"):
        simulate(dae, prof, t_end=-1.0)
    with pytest.raises(ValueError, match="dt"):
        simulate(dae, prof, dt=0.0)
    with pytest.raises(ValueError, match="suit"):
        simulate(dae, prof, suit="pneumatic")


def test_summary_reads_the_symptoms_of_a_gradual_onset():
    """summary.json's symptom keys (issue 20, item 6) against the indicator outputs read
    directly: the first sample with each indicator on and G there; the time with eye-level
    systolic pressure below the intraocular pressure from the outputs on the grid."""
    from antig.model import load_model
    from antig.model.dae import build_dae

    d = build_dae(load_model("reference-adult"))
    r = simulate(d, profiles.GProfile([0.0, 2.0, 82.0], [1.0, 1.0, 9.0]), t_end=82.0, dt=0.05)
    s = r.summary()
    for name in ("pll", "blackout", "gloc"):
        k = int(np.argmax(r[name] > 0.5))
        assert r[name][k] > 0.5 and s[f"t_{name}_s"] == r.t[k] and s[f"g_at_{name}"] == r["gz"][k]
    assert s["first_symptom"] == "pll" and s["g_at_first_symptom"] == s["g_at_pll"]
    assert s["g_at_pll"] < s["g_at_blackout"] < s["g_at_gloc"]
    y, iop = r["p_eye_sys"], float(r["iop"][0])
    assert s["iop_mmHg"] == iop and s["min_p_eye_sys_mmHg"] == y.min()
    below = (y[:-1] < iop) & (y[1:] < iop)
    assert s["time_p_eye_sys_below_iop_s"] == pytest.approx(0.05 * below.sum(), abs=1e-9)
    # no symptom at 1 G
    calm = simulate(d, profiles.GProfile([0.0, 10.0], [1.0, 1.0]), t_end=10.0, dt=0.5).summary()
    assert calm["first_symptom"] is None and calm["t_pll_s"] is None and calm["time_p_eye_sys_below_iop_s"] == 0.0
