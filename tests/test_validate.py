"""The validation table (antig validate): its rows, and the comparison with published values.

Rows that the calibrated model meets are asserted; rows it does not meet yet are
expected failures that state the measured value (docs/calibration.md, section 3), so a
recalibration that fixes them fails them (strict xfail) until this file and docs/calibration.md are updated.
"""

import math
import subprocess
import sys

import numpy as np
import pytest

from antig.model import load_model
from antig.model.dae import build_dae
from antig.validate import IOP_MMHG, longest_violation, validation_table


@pytest.fixture(scope="module")
def rows():
    return {r.quantity.split(" (")[0]: r for r in validation_table(build_dae(load_model()))}


EXPECTED = [
    "rest systolic pressure, aortic arch",
    "rest diastolic pressure, aortic arch",
    "rest heart rate",
    "rest cardiac output",
    "blood volume",
    "eye-level pressure loss per G",
    "relaxed rapid-onset tolerance, no suit",
    "tolerance with the standard G-suit",
    "tolerance with G-suit and pressure breathing",
    "baroreflex: peripheral resistance at half its response",
    "heart rate: time to 90 % of its rise",
    "heart rate during sustained high G",
    "cardiac output fall at the end of a 15-s 7 G plateau",
]


def test_rows_present_and_consistent(rows):
    for name in EXPECTED:
        assert name in rows, (name, list(rows))
    for r in rows.values():
        assert math.isfinite(r.model)
        assert r.low <= r.published <= r.high
        assert r.passed == (r.low <= r.model <= r.high)
        assert r.source


@pytest.mark.parametrize("name", EXPECTED[:8] + EXPECTED[9:])
def test_rows_the_model_meets(rows, name):
    r = rows[name]
    assert r.passed, (r.quantity, r.model, r.low, r.high)


def test_suit_adds_at_least_two_g(rows):
    # design.md (Eiken 2007): the suit raises relaxed tolerance from 3.4 to 6.5 G
    gain = rows["tolerance with the standard G-suit"].model - rows["relaxed rapid-onset tolerance, no suit"].model
    assert gain >= 2.0


def test_pressure_breathing_adds_tolerance(rows):
    # Eiken 2007: pressure breathing on top of the suit raises tolerance (6.5 -> 8.0 G);
    # the bisection resolves 0.01 G, so a gain above 0.1 G is a real gain
    gain = rows["tolerance with G-suit and pressure breathing"].model - rows["tolerance with the standard G-suit"].model
    assert gain > 0.1


@pytest.mark.xfail(strict=True, reason="model gap: pressure breathing adds 0.54 G (5.99 -> 6.53 G) where Eiken 2007 measured +1.5 G (6.5 -> 8.0 G) (docs/calibration.md)")
def test_pressure_breathing_benefit(rows):
    assert rows["tolerance with G-suit and pressure breathing"].passed


def test_standard_suit_at_7g_has_no_bolus_overshoot():
    """The suit must help without a hypertensive bolus or a reflex bradycardia.

    The defect this guards against: the abdominal bladder pushed ~500 mL into the chest
    within seconds, heart-level pressure overshot to ~250 mmHg and heart rate fell to
    ~50 /min late in a 7-G plateau.
    """
    from antig.profiles import rapid_onset
    from antig.simulate import simulate

    dae = build_dae(load_model())
    prof = rapid_onset(7.0, hold_s=15.0)
    r = simulate(dae, prof, suit="standard", t_end=prof.duration, dt=0.1)
    t_k = prof.knots[0]
    plateau = (r.t >= t_k[2]) & (r.t <= t_k[3])
    # heart-level mean pressure in centrifuge runs with a suit stays well below 200 mmHg
    # (the suit raises it by tens of mmHg); 200 is far above the resting 97 mmHg
    assert r["p_heart"][plateau].max() < 200.0
    # heart rate rises with sustained +Gz (design.md: 120-160 /min); it must never fall
    # below its resting 70 /min on the plateau
    assert r["hr"][plateau].min() > 70.0
    # a G-suit displaces 300-500 mL from legs and abdomen over tens of seconds: the
    # splanchnic veins give up less than 500 mL, and less than half of it in the
    # first 3 s of the plateau (not a bolus)
    v = r["V_ven_splanchnic"]
    expelled = v[0] - v[plateau].min()
    k3 = int(np.searchsorted(r.t, t_k[2] + 3.0))
    assert 0.0 < expelled < 500.0
    assert v[0] - v[k3] < 0.5 * expelled


def test_longest_violation():
    t = [0, 1, 2, 3, 4, 5, 6]
    y = [30, 20, 10, 25, 10, 10, 10]
    assert longest_violation(t, y, 21.0) == 2.0  # from t=4 to t=6
    assert longest_violation(t, [30] * 7, IOP_MMHG) == 0.0


def test_cli_validate_prints_table():
    out = subprocess.run([sys.executable, "-m", "antig", "validate"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "relaxed rapid-onset tolerance" in out.stdout and "rows within the published range" in out.stdout
