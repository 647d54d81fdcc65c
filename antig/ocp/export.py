"""Write an :class:`antig.ocp.solve.OptimizationResult` into a directory (atomically).

Files: ``schedule.csv`` (t_s, suit_<bladder>_kPa for every bladder: the format
``antig simulate --suit FILE.csv`` reads), ``result.json``, ``valve_table.csv`` (gz,
suit_kPa: the optimal command against G during the onset, an APPROXIMATION: the schedule
is a function of time, sampled where G(t) first reaches each G of the grid, so it carries
the anticipation and lags of the optimum, not a G-valve law), ``simulate.toml`` (the
simulation part of the problem with the schedule, for ``antig simulate``) and
``solution.png``; for a maneuver-limit problem also ``profile.csv`` (t_s, gz: the knots of
the optimal G profile), and ``simulate.toml`` flies that profile with the given suit.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np

from .solve import OptimizationResult, dump_toml, simulation_part


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _atomic_csv(path: Path, header: list[str], rows) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{v:.10g}" for v in r])
    os.replace(tmp, path)


def valve_table(res: OptimizationResult, step_g: float = 0.25) -> tuple[list[str], np.ndarray]:
    """(header, rows) of the optimal command against G during the onset (see module notes)."""
    prof = res.problem.problem.profile
    t = np.linspace(res.t_knots[0], res.t_knots[-1], 20001)
    g = np.asarray(prof(t), dtype=float)
    k_peak = int(np.argmax(g))
    g_on, t_on = np.maximum.accumulate(g[: k_peak + 1]), t[: k_peak + 1]
    grid = np.arange(np.ceil(g_on[0] / step_g) * step_g, g_on[-1] + 1e-9, step_g)
    bl = list(res.commands_kPa)
    shared = len({tuple(np.round(v, 12)) for v in res.commands_kPa.values()}) == 1
    cols = ["suit_kPa"] if shared else [f"suit_{b}_kPa" for b in bl]
    rows = []
    for gv in grid:
        i = int(np.searchsorted(g_on, gv - 1e-12))
        i = min(i, len(t_on) - 1)
        tv = t_on[i]
        vals = [np.interp(tv, res.t_knots, res.commands_kPa[b]) for b in (bl[:1] if shared else bl)]
        rows.append([gv, *vals])
    return ["gz", *cols], np.array(rows)


def write_result(res: OptimizationResult, out_dir) -> dict[str, Path]:
    """Write the result files into ``out_dir`` (created); returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    prob, st = res.problem.problem, res.problem.settings
    bl = list(prob.model.suit.bladders)
    files = {}
    sched = out / "schedule.csv"
    _atomic_csv(sched, ["t_s", *[f"suit_{b}_kPa" for b in bl]],
                np.column_stack([res.t_knots, *[res.commands_kPa[b] for b in bl]]))
    files["schedule"] = sched
    head, rows = valve_table(res)
    vt = out / "valve_table.csv"
    _atomic_csv(vt, head, rows)
    files["valve_table"] = vt
    summary = {
        "problem": prob.name,
        "status": res.status,
        "signal": st.signal,
        "threshold_mmHg": st.min_mmHg,
        "bladders": st.bladders,
        "objective": res.objective,
        "effort_kPa2_s": res.effort_kPa2_s,
        "min_margin_mmHg": res.min_margin_mmHg,
        "t_min_margin_s": res.t_min_margin_s,
        "baselines": res.baselines,
        "violation": res.violation,
        "solver": res.solver,
        "maneuver": res.maneuver,
        "notes": "effort = bladder mean of integral u^2 dt (kPa^2 s) on the 0.01-s re-simulation grid; "
                 "margins from re-simulation; valve_table.csv is an approximation (see antig/ocp/export.py)",
    }
    rj = out / "result.json"
    _atomic_text(rj, json.dumps(summary, indent=2, default=float))
    files["result"] = rj
    sim = simulation_part(prob.file, prob.raw)
    sim["suit"]["schedule"] = "schedule.csv"
    if res.maneuver is not None:  # the optimal G profile (and a given suit, exactly)
        sim["profile"] = {"kind": "points", "t_s": res.maneuver["t_knots_s"], "gz": res.maneuver["g_knots"],
                          "smooth_s": res.maneuver["profile_smooth_s"]}
        if res.problem.maneuver.suit == "given":
            sim["suit"]["schedule"] = simulation_part(prob.file, prob.raw)["suit"]["schedule"]
        prof_csv = out / "profile.csv"
        _atomic_csv(prof_csv, ["t_s", "gz"], np.column_stack([res.maneuver["t_knots_s"], res.maneuver["g_knots"]]))
        files["profile"] = prof_csv
    sim.setdefault("simulation", {})
    sim["simulation"] = {**sim["simulation"], "t_end_s": float(prob.t_end_s), "dt_s": 0.01}
    sim["name"] = f"{prob.name}-solution"
    toml_path = out / "simulate.toml"
    _atomic_text(toml_path, dump_toml(sim))
    files["simulate"] = toml_path
    from ..plots import plot_simulation

    png = out / "solution.png"
    plot_simulation(res.resim, png, threshold_mmHg=st.min_mmHg,
                    compare={"no suit": res.baseline_results["none"],
                             "standard valve": res.baseline_results["standard"]},
                    label="optimised")
    files["plot"] = png
    return files
