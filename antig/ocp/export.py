"""Write an :class:`antig.ocp.result.OptimizationResult` into a directory: schedule, valve
table, trajectory, summary, result record, simulate.toml and figure, each written atomically
(the files and their columns: docs/outputs.md).
"""

from __future__ import annotations

import copy
import hashlib
import json
import platform
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import units
from ..atomic import write_bytes, write_csv, write_text
from ..model.dae import VALVE_WIDTH_MMHG
from .settings import dump_toml
from .valve_law import flown_profile, valve_table, valve_table_check

if TYPE_CHECKING:  # annotations only: the writer does not depend on the result's module
    from .result import OptimizationResult

__all__ = ["RESULT_FIELDS", "prepare_out_dir", "valve_table", "valve_table_check", "write_result",
           "sha256_of", "package_versions", "public_status"]

#: result.json's fields (top level and nested), as documented in docs/outputs.md
RESULT_FIELDS = {
    "": ["status", "problem", "objective", "objective_kind", "effort_kPa2_s", "constraint",
         "bladders", "baselines", "valve_table", "violation", "maneuver", "solver", "files", "versions",
         "messages", "notes"],
    "constraint": ["signal", "min_mmHg", "from_s", "above_g", "min_margin_mmHg", "t_min_margin_s"],
    "baselines.none": ["objective", "effort_kPa2_s", "min_margin_mmHg", "t_min_margin_s"],
    "valve_table": ["file", "min_margin_mmHg", "t_min_margin_s", "effort_kPa2_s", "loss_mmHg"],
    "solver": ["name", "linear_solver", "transcription", "return_status", "iterations", "solve_time_s",
               "build_time_s", "total_time_s", "n_variables", "n_constraints", "intervals", "backoff_mmHg",
               "valve_width_mmHg", "homotopy", "initial_guess", "derivatives", "mesh_sequence",
               "smoothness_continuation", "clock", "beats"],
    "files.model": ["path", "sha256"],
    "versions": ["antig", "casadi", "numpy", "scipy", "python"],
}


def public_status(status: str, return_status: str | None = None) -> str:
    """The status as result.json reports it: ``optimal``, ``acceptable``, ``infeasible`` or
    ``failed``.

    Parameters
    ----------
    status : str
        An :attr:`OptimizationResult.status`.
    return_status : str, optional
        IPOPT's return status of the final solve: an optimum found at IPOPT's acceptable
        tolerance only (``Solved_To_Acceptable_Level``) is reported as ``acceptable``.

    Returns
    -------
    str
    """
    if status == "optimal" and return_status == "Solved_To_Acceptable_Level":
        return "acceptable"
    return status if status in ("optimal", "infeasible") else "failed"


def prepare_out_dir(out_dir, force: bool = False, names=()) -> Path:
    """Create ``out_dir``; refuse to overwrite result files in it unless ``force``.

    Parameters
    ----------
    out_dir : str or Path
        The output directory (created with its parents).
    force : bool
        Allow overwriting files already there.
    names : iterable of str
        The files about to be written; only these count as a clash.

    Returns
    -------
    Path
        The directory.

    Raises
    ------
    FileExistsError
        If ``out_dir`` exists and is not a directory, or a file of ``names`` already
        exists and ``force`` is false (nothing is written).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"{out}: exists and is not a directory")
    clash = [n for n in names if (out / n).exists()]
    if clash and not force:
        raise FileExistsError(f"{out}: already holds {', '.join(clash)}; use --force to overwrite")
    out.mkdir(parents=True, exist_ok=True)
    return out


def sha256_of(path) -> str | None:
    """Hex SHA-256 of a file's bytes (None when there is no file).

    Parameters
    ----------
    path : str, Path or None
        The file.

    Returns
    -------
    str or None
        64 hex digits, or None if the file cannot be read (or ``path`` is None).
    """
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except (OSError, TypeError):
        return None


def package_versions() -> dict[str, str]:
    """Versions of antig, casadi, numpy, scipy and Python (for result files).

    Returns
    -------
    dict of str to str
        Package -> version (``"unknown"`` for a package without metadata).
    """
    out = {}
    for pkg in ("antig", "casadi", "numpy", "scipy"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    out["python"] = platform.python_version()
    return out


def _json_safe(obj):
    """Plain JSON types; non-finite floats become null (JSON has no inf/nan)."""
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return _json_safe(obj.tolist())
    return obj


#: every file write_result writes (prepare_out_dir refuses to overwrite them without force)
OUTPUT_FILES = ("schedule.csv", "valve_table.csv", "trajectory.csv", "summary.json", "result.json",
                "simulate.toml", "solution.png", "profile.csv")


def result_record(res: OptimizationResult, valve: dict | None = None) -> dict:
    """result.json's content (see :data:`RESULT_FIELDS` and docs/outputs.md).

    Parameters
    ----------
    res : OptimizationResult
        A solve's result.
    valve : dict, optional
        The valve-table entry (``file`` and the fields of :func:`valve_table_check`).

    Returns
    -------
    dict
        Plain JSON types (non-finite numbers as None); pressures in mmHg, commands in
        kPa, effort in kPa^2 s, times in s.
    """
    prob, st = res.problem.problem, res.problem.settings
    sv = res.solver
    return _json_safe({
        "status": public_status(res.status, (res.solver or {}).get("return_status")),
        "problem": prob.name,
        "objective": res.objective,
        "objective_kind": st.objective,
        "effort_kPa2_s": res.effort_kPa2_s,
        "constraint": {"signal": st.signal, "min_mmHg": st.min_mmHg, "from_s": st.from_s,
                       "above_g": st.above_g, "min_margin_mmHg": res.min_margin_mmHg,
                       "t_min_margin_s": res.t_min_margin_s},
        "bladders": {"mode": st.bladders, "names": list(prob.model.suit.bladders),
                     "max_kPa": st.max_kPa, "rate_limit_kPa_per_s": st.rate_limit_kPa_per_s,
                     "causal": st.causal,
                     "opening_g": st.causal_opening_g(prob.model.suit) if st.causal else None,
                     "ready_kPa": st.ready_kPa if st.causal else None},
        "baselines": {k: {f: v.get(f) for f in RESULT_FIELDS["baselines.none"]} for k, v in res.baselines.items()},
        "valve_table": valve,
        "violation": res.violation,
        "maneuver": res.maneuver,
        "solver": {
            "name": sv.get("name", "ipopt"),
            "linear_solver": sv.get("linear_solver", "mumps"),
            "transcription": sv.get("transcription", "collocation"),
            "return_status": sv.get("return_status"),
            "iterations": sv.get("iterations"),
            "solve_time_s": sv.get("solve_time_s"),
            "build_time_s": sv.get("build_time_s"),
            "total_time_s": sv.get("total_s"),
            "n_variables": sv.get("n_variables"),
            "n_constraints": sv.get("n_constraints"),
            "intervals": sv.get("intervals"),
            "backoff_mmHg": sv.get("backoff_mmHg", 0.0),
            # maneuver problems solve on the model's valves (no homotopy)
            "valve_width_mmHg": sv.get("valve_width_mmHg", VALVE_WIDTH_MMHG),
            "homotopy": sv.get("homotopy", []),
            # what started the cold solve (maneuver problems: their own guess, null)
            "initial_guess": sv.get("initial_guess"),
            # how IPOPT got its derivatives ("auto" resolved: structured or compiled)
            "derivatives": sv.get("derivatives"),
            # coarser grids solved first to start this one (maneuver problems: none)
            "mesh_sequence": sv.get("mesh_sequence", []),
            # larger smoothness weights solved first to start this one
            "smoothness_continuation": sv.get("smoothness_continuation", []),
            # the NLP's independent variable: "time", or "phase" for the pulsatile fidelity
            "clock": sv.get("clock", "time"),
            "beats": sv.get("beats"),
        },
        "files": {"model": {"path": str(prob.model.file), "sha256": sha256_of(prob.model.file)},
                  "problem": {"path": str(prob.file), "sha256": sha256_of(prob.file)}},
        "versions": package_versions(),
        "messages": list(res.messages),
        "notes": "effort = bladder mean of integral u^2 dt (kPa^2 s) on the 0.01-s re-simulation grid; "
                 "margins are signal - threshold from the re-simulation, not from the NLP; "
                 "valve_table is the schedule condensed into a G-valve law, re-simulated",
    })


def write_result(res: OptimizationResult, out_dir, force: bool = True) -> dict[str, Path]:
    """Write the result files into ``out_dir`` (created).

    Parameters
    ----------
    res : OptimizationResult
        A solve's result.
    out_dir : str or Path
        Output directory.
    force : bool
        Overwrite files of an earlier run (the CLI passes its ``--force``).

    Returns
    -------
    dict of str to Path
        The written files by kind.

    Raises
    ------
    FileExistsError
        From :func:`prepare_out_dir`, when ``force`` is false and result files exist.
    """
    out = prepare_out_dir(out_dir, force, OUTPUT_FILES)
    prob, st = res.problem.problem, res.problem.settings
    bl = list(prob.model.suit.bladders)
    files = {}
    sched = out / "schedule.csv"
    prof = flown_profile(res)
    gz = np.asarray(prof(res.t_knots), dtype=float)
    onset = prof.onset()
    kpa = [np.asarray(res.commands_kPa[b], dtype=float) for b in bl]
    t_on = res.t_knots - (onset if onset is not None else np.nan)
    write_csv(sched, ["t_s", "t_from_onset_s", "gz", *[f"suit_{b}_cmd_kPa" for b in bl],
                      *[f"suit_{b}_cmd_psi" for b in bl]],
              np.column_stack([res.t_knots, t_on, gz, *kpa, *[units.convert(k, "kPa", "psi") for k in kpa]]))
    files["schedule"] = sched
    valve = None
    if res.valve_law is not None:  # the analysis of antig.ocp.valve_law (antig.solve makes it)
        vt = out / "valve_table.csv"
        write_csv(vt, res.valve_law["header"], res.valve_law["rows"])
        files["valve_table"] = vt
        valve = {"file": vt.name, **res.valve_law["check"]}
    files.update({f"resim_{k}": v for k, v in res.resim.write(out).items()})
    rj = out / "result.json"
    write_text(rj, json.dumps(result_record(res, valve), indent=2))
    files["result"] = rj
    # the simulation part as the loader validated it (suit "none", or a maneuver's given
    # suit; paths absolute), with the optimal schedule as its suit
    sim = copy.deepcopy(dict(prob.simulation_table))
    sim["suit"] = dict(sim.get("suit", {}))
    given_suit = sim["suit"].get("schedule", "none")
    sim["suit"]["schedule"] = "schedule.csv"
    if res.maneuver is not None:  # the optimal G profile (and a given suit, exactly)
        sim["profile"] = {"kind": "points", "t_s": res.maneuver["t_knots_s"], "gz": res.maneuver["g_knots"],
                          "smooth_s": res.maneuver["profile_smooth_s"]}
        if res.problem.maneuver.suit == "given":
            sim["suit"]["schedule"] = given_suit
        prof_csv = out / "profile.csv"
        write_csv(prof_csv, ["t_s", "gz"], np.column_stack([res.maneuver["t_knots_s"], res.maneuver["g_knots"]]))
        files["profile"] = prof_csv
    # simulate.toml names no absolute path: a user's model, profile or given-suit file is
    # copied into the output set and named relative to it (a bundled model keeps its name)
    copies = []
    if isinstance(sim.get("model"), str) and Path(sim["model"]).is_absolute():
        copies.append((Path(sim["model"]), "model.toml"))
        sim["model"] = "model.toml"
    if isinstance(sim.get("profile"), dict) and isinstance(sim["profile"].get("file"), str) \
            and Path(sim["profile"]["file"]).is_absolute():
        copies.append((Path(sim["profile"]["file"]), "profile-input.csv"))
        sim["profile"] = {**sim["profile"], "file": "profile-input.csv"}
    if isinstance(sim["suit"].get("schedule"), str) and Path(sim["suit"]["schedule"]).is_absolute():
        copies.append((Path(sim["suit"]["schedule"]), "suit-input.csv"))
        sim["suit"]["schedule"] = "suit-input.csv"
    for src, name in copies:
        write_bytes(out / name, src.read_bytes())
        files[name.split(".")[0].replace("-", "_")] = out / name
    sim.setdefault("simulation", {})
    sim["simulation"] = {**sim["simulation"], "t_end_s": float(prob.t_end_s), "dt_s": 0.01}
    sim["name"] = f"{prob.name}-solution"
    toml_path = out / "simulate.toml"
    write_text(toml_path, dump_toml(sim))
    files["simulate"] = toml_path
    from ..plots import plot_simulation

    png = out / "solution.png"
    plot_simulation(res.resim, png, threshold_mmHg=st.min_mmHg,
                    compare={"no suit": res.baseline_results["none"],
                             "standard valve": res.baseline_results["standard"]},
                    label="optimised")
    files["plot"] = png
    return files
