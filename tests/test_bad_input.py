"""Bad input is refused before any work, with a message that names the file and the key
and, for unit mistakes, says what was probably meant (issue 22, defects 5-7 and 11)."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest

from antig.cli import main
from antig.ocp.design import ProtectionOCP
from antig.ocp.export import public_status
from antig.ocp.settings import dump_toml, load_optimization_problem
from antig.problem import ProblemFileError, load_problem
from antig.simulate import read_suit_csv

ROOT = Path(__file__).resolve().parents[1]
ROR = ROOT / "problems" / "ror-7g.toml"
GOR = ROOT / "problems" / "gor-0.1.toml"


@pytest.mark.parametrize("n", [0, -5, 1, 5001])
def test_intervals_out_of_range_are_bad_input(n, tmp_path, capsys):
    with pytest.raises(ProblemFileError, match="intervals"):
        load_optimization_problem(ROR, intervals=n)
    assert main(["solve", str(ROR), "--intervals", str(n), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "intervals" in err
    with pytest.raises(ValueError, match="intervals"):
        ProtectionOCP(load_optimization_problem(ROR), intervals=n)


def test_suit_pressure_in_the_wrong_unit_gets_a_hint(tmp_path):
    text = re.sub(r"(?m)^max_kPa = .*$", "", ROR.read_text())
    assert "[suit]\n" in text
    p = tmp_path / "psi.toml"
    p.write_text(text.replace("[suit]\n", "[suit]\nmax_psi = 69\n", 1))  # 69 kPa meant
    with pytest.raises(ProblemFileError, match="did you mean kPa") as exc:
        load_optimization_problem(p)
    assert "max_psi" in str(exc.value) and str(p) in str(exc.value)
    # a suit rated higher is declared, then accepted
    p.write_text(text.replace("[suit]\n", "[suit]\nmax_psi = 20\nrated_max_kPa = 150.0\n", 1))
    assert load_optimization_problem(p).settings.max_kPa == pytest.approx(137.9, abs=0.1)


def test_schedule_csv_with_kpa_numbers_under_psi_headers_is_refused(tmp_path):
    csv = tmp_path / "s.csv"
    csv.write_text("t_s,suit_abdomen_cmd_psi\n0,0\n5,60\n")  # 60 kPa written as psi: 413.7 kPa
    with pytest.raises(ValueError, match="kPa numbers under a _psi header") as exc:
        read_suit_csv(csv, ("abdomen", "thigh", "calf"))
    assert "line 3" in str(exc.value)


def test_constraint_window_after_the_run_is_refused(tmp_path):
    text = ROR.read_text()
    assert "from_s = " in text
    p = tmp_path / "late.toml"
    p.write_text(text.replace("from_s = ", "from_s = 1000.0\n# was from_s = ", 1))
    with pytest.raises(ProblemFileError, match="from_s.*constraint would hold nowhere"):
        load_optimization_problem(p)


def test_run_shorter_than_its_profile_warns(tmp_path):
    text = GOR.read_text()
    p = tmp_path / "short.toml"
    start = text.index("[simulation]")
    end = text.find("\n[", start + 1)
    p.write_text(text[:start] + "[simulation]\nt_end_s = 10.0\n" + (text[end:] if end > 0 else ""))
    with pytest.warns(UserWarning, match="ends before the G profile"):
        load_problem(p)


@pytest.mark.parametrize("dt", ["1e-9", "0.0"])
def test_output_step_too_fine_is_refused(dt, tmp_path):
    text = GOR.read_text()
    p = tmp_path / "dt.toml"
    start = text.index("[simulation]")
    end = text.find("\n[", start + 1)
    p.write_text(text[:start] + f"[simulation]\ndt_s = {dt}\n" + (text[end:] if end > 0 else ""))
    with pytest.raises(ProblemFileError, match="dt_s"):
        load_problem(p)


def test_antig_without_a_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "usage" in capsys.readouterr().out.lower()


def test_acceptable_is_reported_as_acceptable():
    assert public_status("optimal", "Solved_To_Acceptable_Level") == "acceptable"
    assert public_status("optimal", "Solve_Succeeded") == "optimal"
    assert public_status("infeasible", "Infeasible_Problem_Detected") == "infeasible"
    assert public_status("failed", "Maximum_Iterations_Exceeded") == "failed"


def test_a_name_with_a_newline_is_written_as_valid_toml():
    import tomllib

    data = {"name": "two\nlines \"quoted\" \\ back", "suit": {"schedule": "schedule.csv"}}
    assert tomllib.loads(dump_toml(data)) == data


def test_shipped_problems_load_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for p in sorted((ROOT / "problems").glob("*.toml")):
            try:
                load_optimization_problem(p)
            except ProblemFileError as exc:
                if "expected \"optimize\"" not in str(exc):
                    raise
                load_problem(p)


def test_a_file_that_is_not_utf8_is_named_in_the_message(tmp_path, capsys):
    p = tmp_path / "latin1.toml"
    p.write_bytes(b'schema = "antig-problem/1"\nname = "\xff\xfe"\n')
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert str(p) in err and "UTF-8" in err


def test_the_peak_objective_prints_its_progress(capsys):
    """The progress printer of the peak objective used a name it never imported (a NameError
    without --quiet); ruff's pyflakes rules now catch such a name in CI."""
    op = load_optimization_problem(ROR, intervals=8, overrides={"objective.kind": "peak",
                                                                "solver.mesh_sequence": False})
    from antig.ocp.design import solve

    res = solve(op, verbose=True)
    assert res.status in ("optimal", "infeasible", "failed")
    assert "IPOPT iter" in capsys.readouterr().out


@pytest.mark.parametrize("old, new, key", [
    ('model = "reference-adult"', 'model = "/etc/passwd.toml"', "model"),
    ('model = "reference-adult"', 'model = "../../../../etc/x.toml"', "model"),
    ('[suit]\n', '[suit]\n# ', "schedule"),  # replaced below by an outside schedule
])
def test_paths_in_a_problem_file_are_confined_to_its_folder(tmp_path, old, new, key):
    text = GOR.read_text()
    if key == "schedule":
        text = re.sub(r'(?m)^schedule = .*$', 'schedule = "../outside.csv"', text)
        (tmp_path.parent / "outside.csv").write_text("t_s,suit_abdomen_cmd_kPa\n0,0\n1,1\n")
    else:
        assert old in text
        text = text.replace(old, new, 1)
    p = tmp_path / "p.toml"
    p.write_text(text)
    with pytest.raises(ProblemFileError, match="outside the problem file's folder") as exc:
        load_problem(p)
    assert key in str(exc.value)


def test_an_error_never_echoes_the_files_contents(tmp_path):
    secret = tmp_path / "secret.csv"
    secret.write_text("root:x:0:0:the first line of a private file\nmore\n")
    with pytest.raises(ValueError) as exc:
        read_suit_csv(secret)
    assert "root:x" not in str(exc.value) and "private" not in str(exc.value)
    secret.write_text("t_s,suit_abdomen_cmd_kPa\n0,0\n1,hunter2\n")
    with pytest.raises(ValueError) as exc:
        read_suit_csv(secret)
    assert "hunter2" not in str(exc.value) and "column 2" in str(exc.value)


@pytest.mark.parametrize("argv", [
    ["walls", "--stretch", "1e308"], ["walls", "--stretch", "-1"], ["walls", "--stretch", "nan"],
    ["check", str(ROR), "--intervals", "-5"], ["simulate", str(GOR), "--out", "", "--suit", "none"],
    ["sensitivity", str(ROR), "--params", "A", "--intervals", "0", "--out", "unused"],
])
def test_command_line_overrides_are_checked_like_the_file(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err


def test_profile_table_unknown_key_and_wrong_type_name_the_file_and_key(tmp_path):
    """The [profile] table is read by antig.schema.Section with the kind's own keys (the
    kinds catalogue, antig.profiles.kinds): an unknown key, a wrong type and a unit
    mistake in a key's name get the message of every other table."""
    text = ROR.read_text()
    assert "[profile]\n" in text
    p = tmp_path / "prof.toml"
    p.write_text(text.replace("[profile]\n", "[profile]\nhold_min = 0.25\n", 1))  # minutes, not hold_s
    with pytest.raises(ProblemFileError) as exc:
        load_problem(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}: [profile]: unknown key(s) 'hold_min'; known keys: ")
    assert "hold_s" in msg and "peak_g" in msg
    p.write_text(re.sub(r"(?m)^peak_g = .*$", 'peak_g = "7"', text, count=1))
    with pytest.raises(ProblemFileError, match=re.escape(f"{p}: [profile] key 'peak_g': expected a number, got '7'")):
        load_problem(p)
    p.write_text(re.sub(r"(?m)^peak_g = .*$", "peak_g = 70.0", text, count=1))
    with pytest.raises(ProblemFileError, match=re.escape(f"{p}: [profile]: peak_g = 70 G is outside")):
        load_problem(p)
    assert main(["check", str(p)]) == 2
