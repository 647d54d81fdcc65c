"""Problem files (antig.problem) and the ``antig simulate`` command.

Every shipped problem loads and simulates; bad problem files stop with an error that
names the file and the key; the command line writes the documented files and returns
exit code 2 (no traceback) for bad input.
"""

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from antig.model import ModelFileError
from antig.model.dae import build_dae
from antig.problem import ProblemFileError, load_problem
from antig.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
MODEL_FILE = ROOT / "models" / "reference-adult.toml"

SUMMARY_KEYS = ("min_p_eye_mmHg", "t_min_p_eye_s", "max_hr_per_min", "min_co_L_per_min")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_problems_are_shipped():
    assert len(PROBLEMS) >= 1
    assert "ror-7g.toml" in [p.name for p in PROBLEMS]


# ------------------------------------------------------------------ shipped problems
@pytest.fixture(scope="module")
def daes():
    """One beat-averaged DAE per model (the problems share their model)."""
    cache = {}

    def get(spec):
        if spec.file not in cache:
            cache[spec.file] = build_dae(spec, "beat-averaged")
        return cache[spec.file]

    return get


@pytest.mark.parametrize("path", PROBLEMS, ids=[p.stem for p in PROBLEMS])
def test_shipped_problem_simulates(path, daes):
    prob = load_problem(path)
    assert prob.file == path and prob.name
    assert prob.t_end_s > float(prob.profile.knots[0][0]) and prob.dt_s > 0
    dae = daes(prob.model)
    # coarse output grid (0.2 s) to keep it fast: the integrator's steps are adaptive,
    # the grid only sets where outputs are reported
    # an optimisation problem's suit is what antig solve computes: simulate its baseline
    suit = "standard" if prob.suit == "optimize" else prob.suit
    r = simulate(dae, prob.profile, suit=suit, pressure_breathing=prob.pressure_breathing,
                 t_end=prob.t_end_s, dt=0.2)
    assert r.t[0] == pytest.approx(float(prob.profile.knots[0][0]))
    assert r.t[-1] == pytest.approx(prob.t_end_s)
    for name, v in r.outputs.items():
        assert v.shape == r.t.shape, name
        assert np.all(np.isfinite(v)), name
    s = r.summary()
    # numbers finite; the symptom keys are None where a symptom is not reached (docs/outputs.md)
    assert all(math.isfinite(v) for v in s.values() if isinstance(v, float)), s
    assert all(v is None or isinstance(v, (float, str)) for v in s.values()), s
    # the run follows the problem's profile (max G to 1e-6 G: smoothing is far below that
    # on a plateau and the grid hits the plateaus of the shipped profiles)
    assert s["max_gz"] == pytest.approx(float(np.max(prob.profile(r.t))), abs=1e-6)
    # 1e-9 relative: volume conservation (see test_simulate)
    assert s["blood_volume_drift_rel"] < 1e-9


# ------------------------------------------------------------------ bad problem files
GOOD = """schema = "antig-problem/1"
name = "t"
description = "test problem"
model = "reference-adult"
fidelity = "beat-averaged"

[profile]
kind = "rapid-onset"
peak_g = 4.0
hold_s = 2.0

[suit]
schedule = "standard"
pressure_breathing = false

[simulation]
t_end_s = 8.0
dt_s = 0.1
"""


def _variant(tmp_path, old, new, name="p.toml"):
    assert old in GOOD
    path = tmp_path / name
    path.write_text(GOOD.replace(old, new, 1))
    return path


def test_good_problem_loads(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    prob = load_problem(path)
    assert (prob.fidelity, prob.suit, prob.pressure_breathing) == ("beat-averaged", "standard", False)
    assert (prob.t_end_s, prob.dt_s) == (8.0, 0.1)
    assert prob.profile.peak == 4.0
    assert load_problem(path, suit_override="none").suit == "none"
    assert load_problem(path, fidelity_override="pulsatile").fidelity == "pulsatile"


BAD_PROBLEMS = {
    # case: (old, new, exception, text that must name the key)
    "unknown top-level key": ('fidelity = "beat-averaged"', 'fidelity = "beat-averaged"\ncolour = "red"',
                              ProblemFileError, "colour"),
    "unknown [suit] key": ("pressure_breathing = false", "pressure_breathing = false\nvalve = 2",
                           ProblemFileError, "valve"),
    "unknown [simulation] key": ("dt_s = 0.1", "dt_s = 0.1\nsolver = 'rk4'", ProblemFileError, "solver"),
    "unknown profile kind": ('kind = "rapid-onset"', 'kind = "loop"', ProblemFileError, "kind"),
    "unknown profile key": ("hold_s = 2.0", "hold_s = 2.0\nheight_m = 3", ProblemFileError, "height_m"),
    "bad fidelity": ('fidelity = "beat-averaged"', 'fidelity = "exact"', ProblemFileError, "fidelity"),
    "missing model key": ('model = "reference-adult"\n', "", ProblemFileError, "model"),
    "bad schema": ('schema = "antig-problem/1"', 'schema = "antig-problem/9"', ProblemFileError, "schema"),
    "bad suit schedule": ('schedule = "standard"', 'schedule = "maximal"', ProblemFileError, "schedule"),
    "pressure_breathing not bool": ("pressure_breathing = false", 'pressure_breathing = "yes"',
                                    ProblemFileError, "pressure_breathing"),
    "t_end before start": ("t_end_s = 8.0", "t_end_s = -1.0", ProblemFileError, "t_end_s"),
    "t_end at start": ("t_end_s = 8.0", "t_end_s = 0.0", ProblemFileError, "t_end_s"),
    "zero dt": ("dt_s = 0.1", "dt_s = 0.0", ProblemFileError, "dt_s"),
}


@pytest.mark.parametrize("case", list(BAD_PROBLEMS))
def test_bad_problem_names_file_and_key(case, tmp_path):
    old, new, exc_type, key = BAD_PROBLEMS[case]
    path = _variant(tmp_path, old, new)
    with pytest.raises(exc_type) as exc:
        load_problem(path)
    msg = str(exc.value)
    assert str(path) in msg, msg
    assert key in msg, msg


def test_problem_not_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("schema = \n")
    with pytest.raises(ProblemFileError, match="not valid TOML") as exc:
        load_problem(path)
    assert str(path) in str(exc.value)


def test_problem_not_found(tmp_path):
    with pytest.raises(ProblemFileError, match="not found") as exc:
        load_problem(tmp_path / "nope.toml")
    assert "nope" in str(exc.value) and "ror-7g" in str(exc.value)  # lists the bundled ones


def test_unknown_model_names_the_model(tmp_path):
    path = _variant(tmp_path, 'model = "reference-adult"', 'model = "no-such-model"')
    with pytest.raises(ModelFileError) as exc:
        load_problem(path)
    assert "no-such-model" in str(exc.value) and "reference-adult" in str(exc.value)


def test_unknown_model_names_the_problem_file(tmp_path):
    path = _variant(tmp_path, 'model = "reference-adult"', 'model = "no-such-model"')
    with pytest.raises((ModelFileError, ProblemFileError)) as exc:
        load_problem(path)
    assert str(path) in str(exc.value), str(exc.value)


def _bad_model(tmp_path):
    """A copy of the reference model with an unknown key in [blood], next to a problem."""
    text = MODEL_FILE.read_text()
    assert "[blood]\n" in text
    model = tmp_path / "bad-model.toml"
    model.write_text(text.replace("[blood]\n", '[blood]\nhaematocrit = { value = 0.45, unit = "1", source = "x" }\n', 1))
    problem = _variant(tmp_path, 'model = "reference-adult"', 'model = "bad-model.toml"')
    return problem, model


def test_bad_model_file_names_model_file_and_key(tmp_path):
    problem, model = _bad_model(tmp_path)
    with pytest.raises(ModelFileError) as exc:
        load_problem(problem)
    msg = str(exc.value)
    assert str(model) in msg and "haematocrit" in msg and "[blood]" in msg, msg


def test_bad_suit_csv_in_problem(tmp_path):
    (tmp_path / "s.csv").write_text("t_s,suit_chest_cmd_kPa\n0,0\n1,1\n")
    path = _variant(tmp_path, 'schedule = "standard"', 'schedule = "s.csv"')
    with pytest.raises(ProblemFileError) as exc:
        load_problem(path)
    assert "s.csv" in str(exc.value) and "chest" in str(exc.value)


def test_suit_csv_relative_to_problem_file(tmp_path):
    (tmp_path / "s.csv").write_text("t_s,suit_thigh_cmd_kPa\n0,0\n5,10\n")
    path = _variant(tmp_path, 'schedule = "standard"', 'schedule = "s.csv"')
    prob = load_problem(path)
    assert set(prob.suit.bladders_kPa) == {"thigh"}


# ------------------------------------------------------------------ command line
def run_cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "antig", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def _read_trajectory(path):
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


@pytest.fixture(scope="module")
def cli_ror(tmp_path_factory):
    pytest.importorskip("antig.plots")
    out = tmp_path_factory.mktemp("cli") / "ror"
    res = run_cli("simulate", "problems/ror-7g.toml", "--out", str(out))
    return res, out


def test_cli_simulate_of_an_optimisation_problem_runs_the_standard_valve(cli_ror):
    # problems/ror-7g.toml has [suit] schedule = "optimize": antig simulate says so in one
    # line and simulates the standard G-valve baseline
    res, out = cli_ror
    assert res.returncode == 0 and "Traceback" not in res.stderr
    lines = [ln for ln in res.stdout.splitlines() if "optimisation problem" in ln]
    assert len(lines) == 1 and "standard G-valve" in lines[0]


def test_cli_simulate_writes_documented_files(cli_ror):
    res, out = cli_ror
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    header, rows = _read_trajectory(out / "trajectory.csv")
    assert ",".join(header).startswith("t_s,gz,")
    prob = load_problem(ROOT / "problems" / "ror-7g.toml")
    spec = prob.model
    documented = ["p_eye_mmHg", "p_arch_mmHg", "p_brain_mmHg", "p_carotid_mmHg", "hr_per_min",
                  "co_L_per_min", "sv_mL"]
    documented += [f"V_{c}_mL" for c in spec.compartments] + [f"p_{c}_mmHg" for c in spec.compartments]
    documented += [f"suit_{b}_kPa" for b in spec.suit.bladders]
    assert not sorted(set(documented) - set(header))
    assert len(header) == len(set(header))
    assert {len(r) for r in rows} == {len(header)}
    data = np.array(rows, dtype=float)
    assert np.all(np.isfinite(data))
    col = {h: data[:, k] for k, h in enumerate(header)}
    # the problem's grid: t_end 25 s at dt 0.05 s (1e-9: written with 10 digits)
    assert col["t_s"][0] == pytest.approx(0.0, abs=1e-9)
    assert col["t_s"][-1] == pytest.approx(prob.t_end_s, rel=1e-9)
    np.testing.assert_allclose(np.diff(col["t_s"]), prob.dt_s, rtol=1e-6)
    assert col["gz"].max() == pytest.approx(prob.profile.peak, rel=1e-6)
    assert col["suit_abdomen_kPa"].max() > 10.0  # the standard G-valve inflated

    summary = json.loads((out / "summary.json").read_text())
    for key in SUMMARY_KEYS:
        assert isinstance(summary[key], float) and math.isfinite(summary[key]), key
    # the summary describes the trajectory (beat-averaged run: the columns themselves);
    # 1e-8 relative: the CSV keeps 10 significant digits
    k = int(np.argmin(col["p_eye_mmHg"]))
    assert summary["min_p_eye_mmHg"] == pytest.approx(col["p_eye_mmHg"][k], rel=1e-8, abs=1e-8)
    assert summary["t_min_p_eye_s"] == pytest.approx(col["t_s"][k], abs=1e-8)
    assert summary["max_hr_per_min"] == pytest.approx(col["hr_per_min"].max(), rel=1e-8)
    assert summary["min_co_L_per_min"] == pytest.approx(col["co_L_per_min"].min(), rel=1e-8)

    png = (out / "simulation.png").read_bytes()
    assert png[:8] == PNG_SIGNATURE and len(png) > 1000
    # the command reports what it wrote
    for name in ("trajectory.csv", "summary.json", "simulation.png"):
        assert name in res.stdout


def test_cli_suit_none_changes_the_result(cli_ror, tmp_path):
    res, out = cli_ror
    assert res.returncode == 0, res.stderr
    res2 = run_cli("simulate", "problems/ror-7g.toml", "--out", str(tmp_path / "nosuit"), "--suit", "none")
    assert res2.returncode == 0, res2.stderr
    with_suit = json.loads((out / "summary.json").read_text())
    without = json.loads((tmp_path / "nosuit" / "summary.json").read_text())
    assert without["info"]["suit"] == "none" and with_suit["info"]["suit"] == "standard"
    # the suit raises the lowest eye-level pressure of a 7-G ROR (a strict inequality)
    assert without["min_p_eye_mmHg"] < with_suit["min_p_eye_mmHg"]
    header, rows = _read_trajectory(tmp_path / "nosuit" / "trajectory.csv")
    data = np.array(rows, dtype=float)
    for b in ("abdomen", "thigh", "calf"):
        # no suit: bladders stay empty (1e-9 kPa: rounding)
        assert np.abs(data[:, header.index(f"suit_{b}_kPa")]).max() < 1e-9


def test_cli_suit_csv(cli_ror, tmp_path):
    res, _ = cli_ror
    assert res.returncode == 0, res.stderr
    sched = tmp_path / "schedule.csv"
    sched.write_text("t_s,suit_abdomen_cmd_kPa,suit_thigh_cmd_kPa,suit_calf_cmd_kPa\n0,0,0,0\n2,0,0,0\n3,15,25,35\n30,15,25,35\n")
    res2 = run_cli("simulate", "problems/ror-7g.toml", "--out", str(tmp_path / "csv"), "--suit", str(sched))
    assert res2.returncode == 0, res2.stderr
    header, rows = _read_trajectory(tmp_path / "csv" / "trajectory.csv")
    data = np.array(rows, dtype=float)
    last = data[-1]
    for b, kpa in (("abdomen", 15.0), ("thigh", 25.0), ("calf", 35.0)):
        # 22 s after the last change (bladder lag 0.5 s) the bladder holds the schedule;
        # 1e-6 relative: integrator tolerance and 10-digit output
        assert last[header.index(f"suit_{b}_kPa")] == pytest.approx(kpa, rel=1e-6)
    summary = json.loads((tmp_path / "csv" / "summary.json").read_text())
    assert "schedule" in summary["info"]["suit"]


def test_cli_bad_problem_path_exit_code_2(tmp_path):
    missing = tmp_path / "missing-problem.toml"
    res = run_cli("simulate", str(missing), "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert "missing-problem" in res.stderr
    assert not (tmp_path / "o").exists()


def test_cli_bad_model_exit_code_2(tmp_path):
    problem, model = _bad_model(tmp_path)
    res = run_cli("simulate", str(problem), "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert str(model) in res.stderr and "haematocrit" in res.stderr
    assert not (tmp_path / "o").exists()


def test_cli_bad_problem_key_exit_code_2(tmp_path):
    path = _variant(tmp_path, 'fidelity = "beat-averaged"', 'fidelity = "beat-averaged"\ncolour = "red"')
    res = run_cli("simulate", str(path), "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert str(path) in res.stderr and "colour" in res.stderr


def test_cli_missing_path_with_bundled_stem_exit_code_2(tmp_path):
    missing = tmp_path / "no-such-dir" / "ror-7g.toml"
    res = run_cli("simulate", str(missing), "--out", str(tmp_path / "o"))
    assert res.returncode == 2, res.stdout
    assert "Traceback" not in res.stderr


def test_missing_model_path_with_bundled_stem_is_an_error(tmp_path):
    path = _variant(tmp_path, 'model = "reference-adult"', 'model = "no-such-dir/reference-adult.toml"')
    with pytest.raises((ModelFileError, ProblemFileError)):
        load_problem(path)
