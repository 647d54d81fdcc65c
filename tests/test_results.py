"""What a person does with a result: echo it (a short repr), make a table, plot it inline,
save it and read it back (antig.results, the top-level API)."""

from __future__ import annotations

import numpy as np
import pytest

import antig
from antig.results import REPR_MAX_CHARS, load_result


@pytest.fixture(scope="module")
def sim():
    prob = antig.load_problem("gor-0.1")
    return antig.simulate(antig.build_dae(prob.model), prob.profile, "standard", t_end=20.0, dt=0.1)


@pytest.fixture(scope="module")
def opt():
    # a coarse solve: the point is the result object, not the optimum (tests/test_ocp.py)
    return antig.solve("ror-7g", intervals=24)


def test_simulation_repr_is_short_and_says_what_matters(sim):
    text = repr(sim)
    assert len(text) < REPR_MAX_CHARS and len(text.splitlines()) <= 5
    assert "mmHg" in text and "beat-averaged" in text
    # its numbers are the result's, not a template's
    assert f"{sim.summary()['min_p_eye_mmHg']:.1f} mmHg" in text


def test_optimization_repr_is_short_and_gives_status_effort_and_margins(opt):
    text = repr(opt)
    assert len(text) < REPR_MAX_CHARS and len(text.splitlines()) <= 8
    assert f"status {opt.status}" in text and f"{opt.effort_kPa2_s:.1f} kPa^2 s" in text
    assert "baseline standard" in text and "mmHg" in text


def test_dataframes_carry_the_csv_columns(sim, opt):
    df = sim.to_dataframe()
    assert list(df.columns) == [c for c, _ in sim.columns()]
    np.testing.assert_array_equal(df["p_eye_mmHg"].to_numpy(), sim["p_eye"])
    dfo = opt.to_dataframe()
    assert "suit_abdomen_cmd_kPa" in dfo.columns and "p_eye_mmHg" in dfo.columns
    np.testing.assert_allclose(dfo["suit_abdomen_cmd_kPa"].to_numpy(),
                               np.interp(opt.t, opt.t_knots, opt.commands_kPa["abdomen"]))


def test_plots_render_inline_without_pyplot(sim, opt):
    for fig in (sim.plot(), opt.plot()):
        png = fig._repr_png_()  # what IPython calls for a cell's value
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_save_and_load_result_round_trip(sim, opt, tmp_path):
    files = sim.save(tmp_path / "sim")
    assert files["plot"].is_file()
    back = load_result(tmp_path / "sim")
    assert back.kind == "simulation" and len(repr(back)) < REPR_MAX_CHARS
    np.testing.assert_allclose(back["p_eye"], sim["p_eye"], rtol=1e-9)  # 10 significant digits in the CSV
    np.testing.assert_allclose(back.t, sim.t, rtol=0, atol=1e-12)
    opt.save(tmp_path / "opt")
    ob = antig.load_result(tmp_path / "opt")
    assert ob.kind == "optimization" and ob.record["status"] == "optimal"
    assert ob.record["effort_kPa2_s"] == pytest.approx(opt.effort_kPa2_s, rel=1e-9)
    assert "suit_abdomen_cmd_kPa" in ob.schedule and "t_from_onset_s" in ob.schedule


def test_load_result_refuses_a_folder_that_is_not_antigs(tmp_path):
    with pytest.raises(FileNotFoundError, match="not an antig output folder"):
        load_result(tmp_path)


def test_suit_pressures_are_kpa_in_every_view(sim, opt):
    """The bladder pressures of a result, a DataFrame, a trajectory and a schedule are kPa
    under the same name (suit_<bladder>_kPa), as in the files; the old name warns."""
    df = sim.to_dataframe()
    assert sim.units["suit_abdomen_kPa"] == "kPa"
    np.testing.assert_array_equal(df["suit_abdomen_kPa"].to_numpy(), sim["suit_abdomen_kPa"])
    dfo = opt.to_dataframe()
    for b in opt.commands_kPa:
        name = f"suit_{b}_kPa"
        np.testing.assert_array_equal(opt.trajectory(name), opt.resim[name])
        np.testing.assert_array_equal(dfo[name].to_numpy(), opt.trajectory(name))
        # the schedule's knots are the commands (kPa; negative rounding noise clipped to 0)
        t_k, v_k = opt.schedule.bladders_kPa[b].knots
        np.testing.assert_array_equal(t_k, opt.t_knots)
        np.testing.assert_array_equal(v_k, np.maximum(opt.commands_kPa[b], 0.0))
    with pytest.warns(DeprecationWarning, match="suit_abdomen_kPa") as rec:
        old = opt.trajectory("suit_abdomen")
    assert rec[0].filename == __file__
    np.testing.assert_array_equal(antig.convert(old, "mmHg", "kPa"), opt.trajectory("suit_abdomen_kPa"))
