"""Validation of a model against published physiology (``../shared/design.md``).

:func:`validation_table` simulates the standard tests and compares each result with its
published value and range. Nothing here is tuned per row: the model is the model file,
calibrated once (``docs/calibration.md``). Rows the model cannot match are reported as
failing, not hidden.

Criteria
--------
* Vision (peripheral light loss): eye-level *systolic* arterial pressure falls to the
  intraocular pressure, 21 mmHg (design.md: 20-22 mmHg). Retinal perfusion stops when
  the systolic pressure at the eye no longer exceeds the intraocular pressure (Duane's
  ophthalmodynamometry under +Gz, 1954). The mean-pressure crossing is reported too.
* Buffer: symptoms follow a loss of perfusion only after the tissue's oxygen reserve is
  used up: the "functional buffer period" of the brain is about 5 s (Whinnery, Aviat
  Space Environ Med 1989) and the retina's is similar. A run counts as a loss of vision
  when the criterion is violated for longer than :data:`VISION_BUFFER_S` without a break.
* Tolerance: the highest plateau G of a rapid-onset run (6 G/s, 15-s plateau) without a
  loss of vision, found by bisection to 0.01 G.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .model.dae import CirculationDAE
from .profiles import rapid_onset
from .simulate import simulate

__all__ = [
    "ValidationRow",
    "validation_table",
    "format_table",
    "rapid_onset_tolerance",
    "longest_violation",
    "IOP_MMHG",
    "VISION_BUFFER_S",
]

#: intraocular pressure, the vision criterion (design.md: about 20-22 mmHg)
IOP_MMHG = 21.0
#: plateau of the tolerance runs, s
TOLERANCE_HOLD_S = 15.0
#: longest violation of the vision criterion without symptoms (oxygen reserve), s
VISION_BUFFER_S = 4.0


def longest_violation(t, y, criterion) -> float:
    """Longest continuous time (s) for which ``y < criterion`` on the grid ``t``.

    Parameters
    ----------
    t : array_like
        Time grid, s (increasing).
    y : array_like
        The signal on ``t``, e.g. eye-level systolic pressure in mmHg.
    criterion : float
        Threshold in the unit of ``y`` (mmHg for pressures).

    Returns
    -------
    float
        The longest run of consecutive grid points below the criterion, s, measured
        from its first to its last point (0 if ``y`` never falls below).
    """
    below = np.asarray(y) < criterion
    longest, start = 0.0, None
    for k, b in enumerate(below):
        if b and start is None:
            start = t[k]
        if (not b or k == len(below) - 1) and start is not None:
            end = t[k]
            longest = max(longest, end - start)
            start = None
    return float(longest)


@dataclass(frozen=True)
class ValidationRow:
    """One row of the validation table.

    Attributes
    ----------
    quantity : str
    model : float
        The model's value.
    published : float
        Published central value.
    low, high : float
        Published range (the pass band).
    unit : str
    source : str
    passed : bool
    note : str
    """

    quantity: str
    model: float
    published: float
    low: float
    high: float
    unit: str
    source: str
    passed: bool
    note: str = ""


def _row(quantity, model, published, low, high, unit, source, note=""):
    model = float(model)
    return ValidationRow(quantity, model, published, low, high, unit, source,
                         bool(low <= model <= high), note)


def rapid_onset_tolerance(dae: CirculationDAE, suit="none", pressure_breathing=False,
                          signal="p_eye_sys", criterion=IOP_MMHG, hold_s=TOLERANCE_HOLD_S,
                          g_max=12.0, tol_g=0.01, buffer_s=VISION_BUFFER_S) -> float:
    """Highest plateau G (rapid onset, 6 G/s) keeping ``signal`` >= ``criterion``.

    Parameters
    ----------
    dae : CirculationDAE
    suit : {"none", "standard"} or SuitSchedule
    pressure_breathing : bool
    signal : str
        Output compared with the criterion (default eye-level systolic pressure).
    criterion : float
        mmHg.
    hold_s : float
        Plateau duration, s.
    g_max : float
        Upper end of the search, G.
    tol_g : float
        Bisection tolerance, G.
    buffer_s : float
        Longest tolerated continuous violation, s (0: any violation counts).

    Returns
    -------
    float
        Tolerance, G (1.0 if even 1 G fails, ``g_max`` if it never fails).
    """

    def ok(g):
        prof = rapid_onset(g, hold_s=hold_s)
        r = simulate(dae, prof, suit=suit, pressure_breathing=pressure_breathing,
                     t_end=prof.duration, dt=0.1)
        return longest_violation(r.t, r.beat_average(signal), criterion) <= buffer_s

    lo, hi = 1.0, g_max
    if ok(hi):
        return hi
    while hi - lo > tol_g:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def validation_table(dae: CirculationDAE) -> list[ValidationRow]:
    """Simulate the standard tests and compare with published values.

    Parameters
    ----------
    dae : CirculationDAE
        Beat-averaged or pulsatile.

    Returns
    -------
    list of ValidationRow
    """
    rows: list[ValidationRow] = []
    # --- rest, 1 G ----------------------------------------------------------------
    from .profiles import plateau

    rest = simulate(dae, plateau(1.0, 20.0), t_end=20.0, dt=0.01 if dae.fidelity == "pulsatile" else 0.5)
    last = rest.t >= rest.t[-1] - 5.0
    if dae.fidelity == "pulsatile":
        sys_ = rest["p_arch"][last].max()
        dia = rest["p_arch"][last].min()
    else:
        sys_ = rest["p_arch_sys"][-1]
        dia = rest["p_arch_dia"][-1]
    rows += [
        _row("rest systolic pressure, aortic arch", sys_, 120, 110, 130, "mmHg", "design.md (rest, seated, 1 G)"),
        _row("rest diastolic pressure, aortic arch", dia, 80, 70, 90, "mmHg", "design.md"),
        _row("rest heart rate", rest["hr"][-1], 70, 60, 80, "1/min", "design.md"),
        _row("rest cardiac output", rest.beat_average("co")[-1], 5.0, 4.5, 5.5, "L/min", "design.md"),
        _row("blood volume", rest["blood_volume"][-1], 5000, 4500, 5500, "mL", "design.md"),
    ]
    # --- hydrostatics: heart-to-eye column per G between 1 and 3 G ----------------
    gor = simulate(dae, rapid_onset(3.0, rate_g_per_s=0.1, hold_s=0.0), dt=0.1)
    column = gor.beat_average("p_heart") - gor.beat_average("p_eye")
    g = gor["gz"]
    sel = (g > 1.05) & (g < 2.95)
    slope = np.polyfit(g[sel], column[sel], 1)[0]
    spec = dae.spec
    h_eye = spec.levels["eye"]
    rows.append(_row(
        "eye-level pressure loss per G (heart-to-eye column), 1-3 G", slope, 24.5, 22, 27, "mmHg/G",
        "design.md: 0.78 mmHg/cm/G x 30-35 cm",
        f"heart-to-eye {h_eye:.0f} cm along the body, seat back {np.degrees(spec.seat_back_angle):.0f} deg",
    ))
    # --- relaxed rapid-onset tolerance -------------------------------------------
    tol_none = rapid_onset_tolerance(dae, "none")
    tol_none_mean = rapid_onset_tolerance(dae, "none", signal="p_eye")
    rows.append(_row(
        "relaxed rapid-onset tolerance, no suit (vision)", tol_none, 3.4, 3.4, 4.3, "G",
        "Cochran 1954 PLL 4.1 +/- 0.7, blackout 4.7 +/- 0.8; Eiken 2007 3.4 (2.8-4.3)",
        f"eye-level systolic < {IOP_MMHG:g} mmHg for > {VISION_BUFFER_S:g} s; mean-pressure criterion gives {tol_none_mean:.2f} G",
    ))
    tol_suit = rapid_onset_tolerance(dae, "standard")
    rows.append(_row(
        "tolerance with the standard G-suit (vision)", tol_suit, 6.5, 4.5, 9.0, "G",
        "Eiken 2007: G-suit at 10 psi by 9 G, 6.5 G (4.5-9+)",
        "standard valve: 1.5 psi/G from 1.5 G, 10 psi max",
    ))
    tol_pbg = rapid_onset_tolerance(dae, "standard", pressure_breathing=True)
    rows.append(_row(
        "tolerance with G-suit and pressure breathing (vision)", tol_pbg, 8.0, 7.0, 9.0, "G",
        "Eiken 2007: suit + pressure breathing ramped to 50 mmHg at 9 G, 8.0 G",
    ))
    # --- baroreflex timing and heart rate ------------------------------------------
    g_test = max(1.5, min(tol_none - 0.3, 3.5))
    prof = rapid_onset(g_test, hold_s=20.0)
    r = simulate(dae, prof, t_end=prof.duration, dt=0.1)
    onset = prof.knots[0][1]
    after = r.t >= onset
    res = r["resistance"][after] - r["resistance"][0]
    frac = res / res[-1] if abs(res[-1]) > 0 else res
    t_half = r.t[after][np.argmax(frac >= 0.5)] - onset
    t_10 = r.t[after][np.argmax(frac >= 0.1)] - onset
    rows.append(_row(
        f"baroreflex: peripheral resistance at half its response (ROR {g_test:.1f} G, no suit)", t_half, 8.0, 6.0, 10.0, "s",
        "seed 000 sec. D: the reflex acts 6-8 s after the pressure change; design.md: compensation begins 6-10 s after",
        f"10 % of the response after {t_10:.1f} s",
    ))
    hr = r["hr"]
    rise = hr[after] - hr[0]
    t_90 = r.t[after][np.argmax(rise >= 0.9 * rise.max())] - onset
    rows.append(_row(
        f"heart rate: time to 90 % of its rise (ROR {g_test:.1f} G, no suit)", t_90, 8.0, 6.0, 10.0, "s",
        "design.md: rises within 6-10 s of G onset",
        f"half of the rise after {r.t[after][np.argmax(rise >= 0.5 * rise.max())] - onset:.1f} s",
    ))
    prof7 = rapid_onset(7.0, hold_s=15.0)
    r7 = simulate(dae, prof7, suit="standard", pressure_breathing=True, t_end=prof7.duration, dt=0.1)
    rows.append(_row(
        "heart rate during sustained high G (ROR 7 G, suit + pressure breathing)", r7["hr"].max(), 140, 120, 160, "1/min",
        "design.md: 120-160 /min during sustained high G",
    ))
    co = r7.beat_average("co")
    # at the end of the plateau (the last corner of the hold), not after the return to 1 G
    t_hold_end = prof7.knots[0][3]
    k_end = int(np.searchsorted(r7.t, t_hold_end, side="right")) - 1
    fall = 100 * (1 - co[k_end] / co[0])
    rows.append(_row(
        "cardiac output fall at the end of a 15-s 7 G plateau (suit + pressure breathing)", fall, 35, 30, 40, "%",
        "design.md: cardiac output falls 30-40 %",
    ))
    return rows


def format_table(rows: list[ValidationRow]) -> str:
    """Plain-text validation table: quantity, model, published (range), unit, pass, source.

    Parameters
    ----------
    rows : list of ValidationRow
        As :func:`validation_table` returns them (each value in its row's unit).

    Returns
    -------
    str
        One line per row and a last line counting the rows within the published range.
    """
    w = max(len(r.quantity) for r in rows)
    lines = [f"{'quantity':<{w}}  {'model':>8}  {'published':>9}  {'range':>13}  {'unit':<7} {'':4}  source / note"]
    for r in rows:
        rng = f"{r.low:g}-{r.high:g}"
        lines.append(
            f"{r.quantity:<{w}}  {r.model:8.2f}  {r.published:9g}  {rng:>13}  {r.unit:<7} "
            f"{'pass' if r.passed else 'FAIL':4}  {r.source}" + (f"; {r.note}" if r.note else "")
        )
    n_pass = sum(r.passed for r in rows)
    lines.append(f"{n_pass} of {len(rows)} rows within the published range")
    return "\n".join(lines)


def rows_as_dicts(rows: list[ValidationRow]) -> list[dict]:
    """The rows as plain dicts (for JSON and plots).

    Parameters
    ----------
    rows : list of ValidationRow
        Rows of :func:`validation_table`.

    Returns
    -------
    list of dict
        One dict per row, its fields as keys (units in the field names).
    """
    return [asdict(r) for r in rows]
