"""The optimal schedule condensed into a G-valve law: the G-to-pressure table of the onset,
and what following it costs, re-simulated (docs/outputs.md, ``valve_table.csv``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import units
from ..simulate import ValveTable, simulate
from .constraint import margin
from .schedule import optimal_profile
from .stage import effort_of

if TYPE_CHECKING:  # annotations only
    from .result import OptimizationResult

__all__ = ["flown_profile", "valve_table", "valve_table_check", "analyse"]


def flown_profile(res: OptimizationResult):
    """The G profile the optimum flies: the problem's, or the optimal one of a maneuver problem.

    Parameters
    ----------
    res : OptimizationResult
        A solve's result.

    Returns
    -------
    GProfile
        G(t) in G, time in s.
    """
    if res.maneuver is not None:
        return optimal_profile(res.maneuver["t_knots_s"], res.maneuver["g_knots"])
    return res.problem.problem.profile


def valve_table(res: OptimizationResult, step_g: float = 0.25) -> tuple[list[str], np.ndarray]:
    """The optimal schedule as a G-to-pressure table (see the module notes).

    Parameters
    ----------
    res : OptimizationResult
        A solve's result.
    step_g : float, optional
        G step of the table (default 0.25 G).

    Returns
    -------
    header : list of str
        ``gz``, then ``suit_<bladder>_cmd_kPa`` for every bladder of the model, then the
        same in psi (``suit_<bladder>_cmd_psi``).
    rows : numpy.ndarray
        One row per G of the grid (step ``step_g``, from the first multiple of the step
        at or above the starting G to the peak G), pressures in kPa, non-decreasing in G.
    """
    prof = flown_profile(res)
    t = np.linspace(res.t_knots[0], res.t_knots[-1], 20001)
    g = np.asarray(prof(t), dtype=float)
    k_peak = int(np.argmax(g))
    g_on, t_on = np.maximum.accumulate(g[: k_peak + 1]), t[: k_peak + 1]
    grid = np.arange(np.ceil(g_on[0] / step_g - 1e-9) * step_g, g_on[-1] + 1e-9, step_g)
    bl = list(res.commands_kPa)
    idx = np.minimum(np.searchsorted(g_on, grid - 1e-12), len(t_on) - 1)
    cols = [np.maximum.accumulate(np.interp(t_on[idx], res.t_knots, res.commands_kPa[b])) for b in bl]
    return (["gz", *[f"suit_{b}_cmd_kPa" for b in bl], *[f"suit_{b}_cmd_psi" for b in bl]],
            np.column_stack([grid, *cols, *[units.convert(c, "kPa", "psi") for c in cols]]))


#: margins closer than this count as equal when the table is compared with the valve, mmHg
TIE_MMHG = 0.05


def valve_table_check(res: OptimizationResult, header, rows) -> dict:
    """Re-simulate the valve table as a G-valve law on the problem's profile.

    The command of each bladder is table(G(t)) (linear between rows, held beyond them);
    the model's bladder delay and rate limit act on it as on any command.

    Parameters
    ----------
    res : OptimizationResult
        The result the table was made from.
    header : list of str
        The table's header (from :func:`valve_table`).
    rows : numpy.ndarray
        The table's rows: G, then pressures in kPa.

    Returns
    -------
    dict
        ``min_margin_mmHg``, ``t_min_margin_s``, ``effort_kPa2_s`` and ``loss_mmHg`` (the
        optimal schedule's margin minus the table's: what condensing it into a valve law
        costs).
    """
    prob, st = res.problem.problem, res.problem.settings
    t = res.resim.t
    prof = flown_profile(res)
    g = np.asarray(prof(t), dtype=float)
    table = ValveTable(rows[:, 0], {h[len("suit_"):-len("_cmd_kPa")]: rows[:, j]
                                    for j, h in enumerate(header) if j > 0 and h.endswith("_cmd_kPa")}, "valve table")
    # the knots of the law in time: every re-simulation step (0.01 s) is fine enough; the
    # same flight as antig simulate --suit valve_table.csv (antig.simulate.ValveTable)
    sched = table.schedule(prof, float(t[0]), float(t[-1]), float(t[1] - t[0]))
    cmds = table.commands(g)
    r = simulate(res.resim.dae, prof, suit=sched,
                 pressure_breathing=prob.pressure_breathing, t_end=float(t[-1]), dt=float(t[1] - t[0]))
    m, tm = margin(r, st)
    bl = list(prob.model.suit.bladders)
    eff = effort_of(t, np.vstack([cmds.get(b, np.zeros_like(t)) for b in bl]))
    return {"min_margin_mmHg": m, "t_min_margin_s": tm, "effort_kPa2_s": eff,
            "loss_mmHg": res.min_margin_mmHg - m}



def analyse(res: OptimizationResult, step_g: float = 0.25) -> dict:
    """Condense a result's schedule into a valve table and re-simulate it (stored in the
    result as ``valve_law``, which the writer writes as ``valve_table.csv``).

    Parameters
    ----------
    res : OptimizationResult
        A solve's result; its ``valve_law`` is set.
    step_g : float, optional
        G step of the table (default 0.25 G).

    Returns
    -------
    dict
        ``header`` and ``rows`` of the table (:func:`valve_table`) and ``check``, its
        re-simulated margin, effort and loss (:func:`valve_table_check`).
    """
    header, rows = valve_table(res, step_g)
    check = valve_table_check(res, header, rows)
    res.valve_law = {"header": header, "rows": rows, "check": check}
    std = (res.baselines or {}).get("standard")
    if std is not None and (check["min_margin_mmHg"] < std["min_margin_mmHg"] - TIE_MMHG or (
            check["min_margin_mmHg"] <= std["min_margin_mmHg"] + TIE_MMHG
            and check["effort_kPa2_s"] > std["effort_kPa2_s"])):
        res.messages.append(
            f"valve_table.csv, flown as a G-valve law, keeps a re-simulated margin of {check['min_margin_mmHg']:.2f} mmHg "
            f"for {check['effort_kPa2_s']:.1f} kPa^2 s: worse than the standard valve ({std['min_margin_mmHg']:.2f} mmHg "
            f"for {std['effort_kPa2_s']:.1f} kPa^2 s). The optimum depends on time, not on G alone: fly schedule.csv, "
            "or the standard valve")
    return res.valve_law
