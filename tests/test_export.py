"""antig solve's output files: exactly the documented columns and fields (docs/outputs.md)."""

import csv
import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pytest

from antig.cli import main
from antig.ocp.export import write_result
from antig.ocp.design import solve

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "ror-7g.toml"
DOC = ROOT / "docs" / "outputs.md"
#: 1 psi = 1 lbf/in^2 = 0.45359237 kg x 9.80665 m/s^2 / (0.0254 m)^2, in kPa: computed here
#: from the definitions of the pound and the inch, independently of antig.units
KPA_PER_PSI = 0.45359237 * 9.80665 / 0.0254**2 / 1000.0


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    res = solve(PROBLEM, intervals=30)
    out = tmp_path_factory.mktemp("solve")
    write_result(res, out)
    return res, out


def _documented_result_fields() -> set[str]:
    """The field names in the tables of docs/outputs.md's result.json section."""
    text = DOC.read_text()
    sec = text[text.index("### result.json"):]
    sec = sec[: sec.index("\n## ")] if "\n## " in sec else sec
    return set(re.findall(r"^\| `([A-Za-z0-9_.]+)` \|", sec, flags=re.M))


def _paths(obj: dict, documented: set[str], prefix: str = "") -> set[str]:
    """Dotted paths of a JSON object, recursing only where the docs list sub-fields."""
    out = set()
    for k, v in obj.items():
        path = prefix + k
        doc_key = re.sub(r"^baselines\.standard", "baselines.none", path)
        doc_key = re.sub(r"^files\.problem", "files.model", doc_key)
        if isinstance(v, dict) and any(d.startswith(doc_key + ".") for d in documented):
            out |= _paths(v, documented, path + ".")
            if prefix:  # nested objects are documented by their leaves only
                continue
        out.add(path)
    return out


def test_result_json_has_exactly_the_documented_fields(solved):
    res, out = solved
    result = json.loads((out / "result.json").read_text())
    documented = _documented_result_fields()
    assert "constraint.min_margin_mmHg" in documented and "solver.n_variables" in documented
    got = _paths(result, documented)
    # the docs describe baselines.standard and files.problem by their twins
    expected = documented | {d.replace("baselines.none", "baselines.standard") for d in documented} \
        | {d.replace("files.model", "files.problem") for d in documented}
    assert got == expected, f"undocumented: {sorted(got - expected)}; missing: {sorted(expected - got)}"
    assert result["status"] in ("optimal", "infeasible", "failed")
    assert result["constraint"]["signal"] == "p_eye"
    # the margin reported is the re-simulation's, recomputed here from trajectory.csv
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["t_s"]) for r in rows])
    p_eye = np.array([float(r["p_eye_mmHg"]) for r in rows])
    c = result["constraint"]
    active = t >= c["from_s"] - 1e-9
    # 10 significant digits in the CSV: 1e-6 mmHg
    assert (p_eye[active] - c["min_mmHg"]).min() == pytest.approx(c["min_margin_mmHg"], abs=1e-6)


def test_result_json_provenance(solved):
    res, out = solved
    result = json.loads((out / "result.json").read_text())
    for kind, path in (("problem", PROBLEM), ("model", ROOT / "models" / "reference-adult.toml")):
        assert Path(result["files"][kind]["path"]).resolve() == path.resolve()
        assert result["files"][kind]["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    import casadi

    assert result["versions"]["casadi"] == casadi.__version__
    s = result["solver"]
    assert s["name"] == "ipopt" and s["n_variables"] > 0 and s["n_constraints"] > 0
    assert s["iterations"] >= 1 and s["build_time_s"] > 0 and s["solve_time_s"] > 0


def test_schedule_csv_columns_and_units(solved):
    res, out = solved
    bl = list(res.problem.problem.model.suit.bladders)
    with (out / "schedule.csv").open() as fh:
        reader = csv.reader(fh)
        header = next(reader)
        data = np.array([[float(c) for c in r] for r in reader])
    assert header == ["t_s", "t_from_onset_s", "gz", *[f"suit_{b}_cmd_kPa" for b in bl],
                      *[f"suit_{b}_cmd_psi" for b in bl]]
    n = len(bl)
    # psi = kPa / 6.894757; 10 significant digits written: 1e-8 relative, 1e-9 psi absolute
    np.testing.assert_allclose(data[:, 3 + n:], data[:, 3:3 + n] / KPA_PER_PSI, rtol=1e-8, atol=1e-9)
    # gz is the problem's profile at the grid times
    prof = res.problem.problem.profile
    g = prof(data[:, 0])
    np.testing.assert_allclose(data[:, 2], g, rtol=1e-8, atol=1e-9)
    assert np.all(np.diff(data[:, 0]) > 0)
    assert data[:, 3:].min() >= 0
    # the onset: the first time G exceeds its initial value by 0.1 G (docs/outputs.md); an
    # independent search on a 1-us grid (the ror-7g onset at 6 G/s from 2 s, its corner
    # smoothed over 25 ms, passes 1.1 G just before 2 s)
    onset = data[0, 0] - data[0, 1]
    np.testing.assert_allclose(data[:, 0] - data[:, 1], onset, atol=1e-9)
    t = np.arange(0.0, 4.0, 1e-6)
    assert onset == pytest.approx(t[np.argmax(prof(t) > float(prof(0.0)) + 0.1)], abs=2e-6)


def test_valve_table_is_a_monotone_law_and_its_loss_is_measured(solved):
    res, out = solved
    bl = list(res.problem.problem.model.suit.bladders)
    with (out / "valve_table.csv").open() as fh:
        reader = csv.reader(fh)
        header = next(reader)
        data = np.array([[float(c) for c in r] for r in reader])
    assert header == ["gz", *[f"suit_{b}_cmd_kPa" for b in bl], *[f"suit_{b}_cmd_psi" for b in bl]]
    np.testing.assert_allclose(np.diff(data[:, 0]), 0.25, atol=1e-9)
    assert np.all(np.diff(data[:, 1:], axis=0) >= 0)
    n = len(bl)
    np.testing.assert_allclose(data[:, 1 + n:], data[:, 1:1 + n] / KPA_PER_PSI, rtol=1e-8, atol=1e-9)
    v = json.loads((out / "result.json").read_text())["valve_table"]
    assert v["file"] == "valve_table.csv"
    assert v["loss_mmHg"] == pytest.approx(res.min_margin_mmHg - v["min_margin_mmHg"], abs=1e-9)


def test_simulate_with_the_valve_table_reproduces_its_check(solved, tmp_path):
    """``antig simulate --suit valve_table.csv`` flies the table as a G-valve law on the
    problem's profile: its minimum of the constrained signal equals the margin the solve
    recorded for the table (result.json valve_table) to 0.1 mmHg (issue 20; the same
    0.01-s knots, so they agree to the integrators' tolerance)."""
    from antig.cli import main

    res, out = solved
    st = res.problem.settings
    assert main(["simulate", str(PROBLEM), "--out", str(tmp_path / "vt"), "--suit", str(out / "valve_table.csv")]) == 0
    with (tmp_path / "vt" / "trajectory.csv").open() as fh:
        reader = csv.reader(fh)
        header = next(reader)
        data = np.array([[float(c) for c in r] for r in reader])
    t, y = data[:, header.index("t_s")], data[:, header.index(f"{st.signal}_mmHg")]
    on = st.constraint.active(t)
    v = json.loads((out / "result.json").read_text())["valve_table"]
    assert (y[on] - st.min_mmHg).min() == pytest.approx(v["min_margin_mmHg"], abs=0.1)


def test_old_column_names_still_read_with_a_warning(tmp_path):
    from antig.simulate import read_suit_csv

    p = tmp_path / "old.csv"
    p.write_text("t_s,gz,suit_abdomen_kPa\n0,1,0\n5,7,20\n")
    with pytest.warns(DeprecationWarning, match="suit_abdomen_kPa"):
        s = read_suit_csv(p, ("abdomen", "thigh", "calf"))
    assert float(s.bladders_kPa["abdomen"](2.5)) == pytest.approx(10.0, abs=1e-6)


def test_out_dir_not_clobbered_without_force(solved, tmp_path, capsys):
    _, out = solved
    target = tmp_path / "existing"
    target.mkdir()
    (target / "result.json").write_text("{\"keep\": true}\n")
    rc = main(["solve", str(PROBLEM), "--out", str(target), "--intervals", "30", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "--force" in err and "Traceback" not in err
    # nothing written, the old file intact
    assert (target / "result.json").read_text() == "{\"keep\": true}\n"
    assert sorted(p.name for p in target.iterdir()) == ["result.json"]


@pytest.mark.slow
def test_quiet_prints_nothing(tmp_path, capsys):
    rc = main(["solve", str(PROBLEM), "--out", str(tmp_path / "q"), "--intervals", "20", "--quiet"])
    cap = capsys.readouterr()
    assert rc in (0, 3)
    assert cap.out == ""
    assert (tmp_path / "q" / "result.json").is_file()


def test_writing_a_result_never_solves_or_simulates(solved, tmp_path, monkeypatch):
    """The writer only writes: the valve law's re-simulation happens in antig.solve."""
    import antig.ocp.design
    import antig.simulate

    res, _ = solved
    # (what the law is worth is issue 20's: on ror-7g the optimum inflates ahead of the
    # onset, so the onset's G-to-pressure table can be empty; the writer must not redo it)
    assert res.valve_law is not None and "check" in res.valve_law

    def forbidden(*a, **k):
        raise AssertionError("the writer simulated or solved")

    monkeypatch.setattr(antig.simulate, "simulate", forbidden)
    monkeypatch.setattr(antig.ocp.valve_law, "simulate", forbidden)
    monkeypatch.setattr(antig.ocp.design.ProtectionOCP, "solve", forbidden)
    files = write_result(res, tmp_path / "again")
    assert files["valve_table"].read_text() == (solved[1] / "valve_table.csv").read_text()
    assert json.loads(files["result"].read_text())["valve_table"] == json.loads(
        (solved[1] / "result.json").read_text())["valve_table"]


def test_simulate_toml_names_no_absolute_path(tmp_path):
    """A user's model file is copied into the output set and named relative to it."""
    import tomllib

    from antig.ocp.settings import load_optimization_problem

    root = Path(__file__).resolve().parents[1]
    (tmp_path / "my-model.toml").write_bytes((root / "models" / "reference-adult.toml").read_bytes())
    text = (root / "problems" / "ror-7g.toml").read_text().replace('model = "reference-adult"',
                                                                   'model = "my-model.toml"', 1)
    p = tmp_path / "p.toml"
    p.write_text(text)
    res = solve(load_optimization_problem(p, intervals=10))
    files = write_result(res, tmp_path / "out")
    sim = tomllib.loads(files["simulate"].read_text())
    assert sim["model"] == "model.toml" and str(tmp_path) not in files["simulate"].read_text()
    assert (tmp_path / "out" / "model.toml").read_bytes() == (tmp_path / "my-model.toml").read_bytes()
    assert main(["check", str(files["simulate"])]) == 0
