"""Suit pressures in the Python API are in kPa, named with their unit, as in the files
(``suit_<bladder>_kPa``); the model keeps mmHg inside. The old mmHg names warn for one
release (CHANGELOG.md, docs/outputs.md "Suit pressures in the Python API")."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from antig import profiles, units
from antig.simulate import SuitSchedule, read_suit_csv, simulate, suit_output

#: 1 psi and 1 mmHg in Pa, typed from their definitions (international pound and inch;
#: conventional millimetre of mercury), independently of antig.units
PSI_PA = 6894.757293168
MMHG_PA = 133.322387415
#: the standard G-valve of models/reference-adult.toml: from 1.5 G, 1.5 psi/G, at most 10 psi
VALVE_START_G, VALVE_GAIN_PSI_PER_G, VALVE_MAX_PSI = 1.5, 1.5, 10.0


@pytest.fixture(scope="module")
def run7(dae):
    """The standard valve through a rapid onset to a 7-G plateau of 15 s."""
    return simulate(dae, profiles.rapid_onset(7.0, hold_s=15.0), suit="standard", dt=0.05)


def _plateau_end(run):
    t_k, g_k = profiles.rapid_onset(7.0, hold_s=15.0).knots
    assert g_k[2] == g_k[3] == 7.0
    return int(np.searchsorted(run.t, t_k[3] - 0.5))  # 14.5 s into the plateau


def test_standard_valve_at_7g_reports_bladder_pressure_in_kpa(run7, spec):
    k = _plateau_end(run7)
    # the valve law by hand: min(gain (G - start), max) in psi, then to mmHg (the model's unit)
    psi = min(VALVE_GAIN_PSI_PER_G * (7.0 - VALVE_START_G), VALVE_MAX_PSI)
    assert psi == 8.25  # on the ramp of the law, away from its corners
    mmhg = psi * PSI_PA / MMHG_PA
    for b in spec.suit.bladders:
        name = suit_output(b)
        assert name == f"suit_{b}_kPa"
        assert run7.units[name] == "kPa"
        # 14.5 s after the onset the bladder (lag 0.5 s, delay 0.2 s) holds its command;
        # 1e-6 relative covers the integrator's tolerance and the valve's rounded corners
        assert run7[name][k] == pytest.approx(units.convert(mmhg, "mmHg", "kPa"), rel=1e-6)
        assert run7[name][k] == pytest.approx(psi * PSI_PA / 1000.0, rel=1e-6)  # 56.88 kPa


def test_outputs_carry_only_the_kpa_names(run7, spec):
    names = list(run7.outputs)
    for b in spec.suit.bladders:
        assert f"suit_{b}_kPa" in names and f"suit_{b}" not in names
        assert f"suit_{b}" not in run7.outputs and f"suit_{b}" not in run7.units
    assert set(run7.units) == set(run7.outputs)
    # the DAE keeps its mmHg output (the model does not change)
    assert run7.dae.output_units["suit_abdomen"] == "mmHg"
    with pytest.raises(KeyError, match="suit_abdomen_kPa"):  # the message lists the outputs
        run7["suit_chest"]


def test_the_new_names_do_not_warn(run7, spec):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for b in spec.suit.bladders:
            run7[f"suit_{b}_kPa"], run7.beat_average(f"suit_{b}_kPa"), run7.units[f"suit_{b}_kPa"]
        run7.columns()
        run7.summary()


def test_dataframe_columns_and_outputs_agree(run7, spec):
    df = run7.to_dataframe()
    cols = dict(run7.columns())
    for b in spec.suit.bladders:
        name = f"suit_{b}_kPa"
        np.testing.assert_array_equal(df[name].to_numpy(), run7[name])
        np.testing.assert_array_equal(cols[name], run7.outputs[name])
        np.testing.assert_array_equal(run7.beat_average(name), run7[name])  # beat-averaged run
    assert not [c for c in df.columns if c.endswith("_kPa_kPa")]


def test_deprecated_mmhg_name_warns_and_gives_mmhg(run7, spec):
    for b in spec.suit.bladders:
        new = f"suit_{b}_kPa"
        with pytest.warns(DeprecationWarning, match=new) as rec:
            old = run7[f"suit_{b}"]
        # the warning points at the caller (this file), so that scripts see it
        assert rec[0].filename == __file__
        # mmHg, the value the DAE computed: the kPa output is it converted with antig.units
        np.testing.assert_array_equal(units.convert(old, "mmHg", "kPa"), run7[new])
        np.testing.assert_allclose(old, run7[new] * 1000.0 / MMHG_PA, rtol=1e-12)
        with pytest.warns(DeprecationWarning, match=new) as rec:
            np.testing.assert_array_equal(run7.outputs[f"suit_{b}"], old)
        assert rec[0].filename == __file__
        with pytest.warns(DeprecationWarning, match=new):
            assert run7.units[f"suit_{b}"] == "mmHg"
        with pytest.warns(DeprecationWarning, match=new) as rec:
            np.testing.assert_array_equal(run7.beat_average(f"suit_{b}"), old)
        assert rec[0].filename == __file__


# ------------------------------------------------------------------------ SuitSchedule
def test_suit_schedule_is_in_kpa_and_simulates_as_the_csv(tmp_path, dae, spec):
    path = tmp_path / "s.csv"
    path.write_text("t_s,suit_abdomen_cmd_kPa,suit_thigh_cmd_kPa\n0,0,0\n2,0,0\n4,20,30\n40,20,30\n")
    from_csv = read_suit_csv(path, tuple(spec.suit.bladders))
    t = np.array([0.0, 2.0, 4.0, 40.0])
    by_hand = SuitSchedule(bladders_kPa={"abdomen": profiles.GProfile(t, [0, 0, 20, 20], smooth_s=0.025),
                                         "thigh": profiles.GProfile(t, [0, 0, 30, 30], smooth_s=0.025)},
                           source="by hand")
    knots = SuitSchedule.from_knots(t, {"abdomen": [0, 0, 20, 20], "thigh": [0, 0, 30, 30]}, "knots")
    for s in (from_csv, by_hand, knots):
        assert float(s.bladders_kPa["abdomen"](20.0)) == pytest.approx(20.0, rel=1e-9)
        assert float(s.bladders_kPa["thigh"](20.0)) == pytest.approx(30.0, rel=1e-9)
        assert s.model_command("calf") is None
    prof = profiles.rapid_onset(4.0, hold_s=10.0)
    runs = [simulate(dae, prof, suit=s, dt=0.1) for s in (from_csv, by_hand, knots)]
    for r in runs[1:]:
        # the same commands (the kPa profiles converted in their knots): rounding only
        np.testing.assert_allclose(r["suit_abdomen_kPa"], runs[0]["suit_abdomen_kPa"], rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(r["p_eye"], runs[0]["p_eye"], rtol=1e-10)
    k = np.searchsorted(runs[0].t, 14.0)
    assert runs[0]["suit_thigh_kPa"][k] == pytest.approx(30.0, rel=1e-6)


def test_suit_schedule_old_mmhg_forms_warn(spec):
    t = np.array([0.0, 10.0])
    mmhg = profiles.GProfile(t, [0.0, 100.0])  # held at 100 mmHg after 10 s
    with pytest.warns(DeprecationWarning, match="bladders_kPa") as rec:
        s = SuitSchedule({"abdomen": mmhg}, "old")  # the old positional form: mmHg profiles
    assert rec[0].filename == __file__
    # its meaning is kept: 100 mmHg is 13.33 kPa
    assert float(s.bladders_kPa["abdomen"](20.0)) == pytest.approx(100.0 * MMHG_PA / 1000.0, rel=1e-6)
    assert float(s.model_command("abdomen")(20.0)) == pytest.approx(100.0, rel=1e-6)
    with pytest.warns(DeprecationWarning, match="bladders_kPa") as rec:
        old = s.bladders
    assert rec[0].filename == __file__
    assert float(old["abdomen"](20.0)) == pytest.approx(100.0, rel=1e-6)
    with pytest.raises(TypeError):
        SuitSchedule()


def test_suit_schedule_pickles():
    import pickle

    s = SuitSchedule.from_knots(np.array([0.0, 1.0]), {"abdomen": [0.0, 10.0]}, "knots")
    back = pickle.loads(pickle.dumps(s))
    assert back.source == "knots" and list(back.bladders_kPa) == ["abdomen"]
    assert float(back.bladders_kPa["abdomen"](5.0)) == pytest.approx(10.0, rel=1e-12)
    assert float(back.model_command("abdomen")(5.0)) == pytest.approx(10.0 * 1000.0 / MMHG_PA, rel=1e-12)
