"""The problem file: what to simulate (and, later, optimise), validated.

A problem file (TOML, in ``problems/``) names a model, a fidelity, a G profile, the suit
and the simulation grid::

    schema = "antig-problem/1"
    name = "ror-7g"
    description = "..."
    model = "reference-adult"        # a bundled model, or a path relative to this file
    fidelity = "beat-averaged"       # or "pulsatile"

    [profile]                        # antig.profiles.get_profile
    kind = "rapid-onset"
    peak_g = 7.0
    rate_g_per_s = 6.0
    hold_s = 15.0

    [suit]
    schedule = "standard"            # "none", "standard", "optimize" or a CSV
    pressure_breathing = false       #   (CSV: t_s, suit_<bladder>_kPa)

    [simulation]
    t_end_s = 25.0                   # default: end of the profile + 5 s
    dt_s = 0.05                      # output grid step

The optimisation sections (``[constraint]``, ``[objective]``, ``[solver]``, and the suit
keys ``bladders``, ``max_kPa``/``max_psi``, ``rate_limit_kPa_per_s``) are read and
validated by :mod:`antig.ocp` (``antig solve``); a simulation ignores them. ``[suit]
delay_s`` (the suit hardware's delay, s) replaces the model's for both. Keys carry
their unit in their name (``_s``, ``_g``, ``_g_per_s``, ``_kPa``, ...). Unknown
sections or keys, wrong types and unphysical values stop with :class:`ProblemFileError`
naming the file and the key.
"""

from __future__ import annotations

import warnings

import numpy as np

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .datasets import data_dir, read_toml
from .schema import Section
from .model.dae import FIDELITIES
from .model.spec import ModelFileError, ModelSpec, load_model, model_path
from .profiles import GProfile, get_profile
from .simulate import ValveTable, read_suit_file

__all__ = ["ProblemFileError", "Problem", "load_problem", "problem_from_table", "problem_path", "SCHEMA"]

SCHEMA = "antig-problem/1"
#: optimisation sections, validated by antig.ocp (antig solve); a simulation ignores them
OPTIMIZATION_SECTIONS = {"constraint", "objective", "solver", "maneuver", "sensitivity"}
_TOP_KEYS = {"schema", "name", "description", "model", "fidelity", "profile", "posture", "lbnp", "suit",
             "simulation"} | OPTIMIZATION_SECTIONS
#: keys of [posture] and of [lbnp] by kind
_POSTURE_KEYS = {"kind", "angle_deg", "t_s"}
_LBNP_KEYS = {"none": {"kind"}, "step": {"kind", "mmHg", "start_s", "duration_s", "positive_pressure"},
              "steps": {"kind", "steps_mmHg", "step_s", "start_s", "positive_pressure"},
              "ramp": {"kind", "rate_mmHg_per_min", "to_mmHg", "start_s"}}
#: the suit's optimisation keys (read by antig.ocp.settings; a simulation ignores them)
SUIT_OPTIMIZATION_KEYS = {"bladders", "max_kPa", "max_psi", "rate_limit_kPa_per_s", "rate_limit_psi_per_s",
                          "rated_max_kPa", "causal", "opening_g", "ready_kPa"}
#: the suit's simulation keys
SUIT_SIMULATION_KEYS = {"schedule", "pressure_breathing", "delay_s"}
_SUIT_KEYS = SUIT_SIMULATION_KEYS | SUIT_OPTIMIZATION_KEYS
_SIM_KEYS = {"t_end_s", "dt_s"}
#: the finest output grid, s, and the most output samples of a run (larger asks are typos
#: that would exhaust memory, not analyses)
MIN_DT_S = 1e-4
MAX_SAMPLES = 1e6


class ProblemFileError(ValueError):
    """A problem file is missing, malformed, or holds an unknown key or invalid value."""


@dataclass(frozen=True)
class Problem:
    """A validated problem.

    Attributes
    ----------
    name, description : str
    file : Path
    model : ModelSpec
    fidelity : str
    profile : GProfile
    suit : str or SuitSchedule
        ``"none"``, ``"standard"`` or a schedule read from a CSV file.
    pressure_breathing : bool
    t_end_s, dt_s : float
    simulation_table : dict
        The validated table of the simulation part (what ``simulate.toml`` is written from).
    settings : OCPSettings or None
        What to optimise (:class:`antig.ocp.settings.OCPSettings`): the ``[constraint]``,
        ``[objective]``, ``[solver]`` sections and the suit's bounds; None for a problem
        that is only simulated.
    maneuver : ManeuverSettings or None
        The ``[maneuver]`` section: G(t) is a decision (optimisation problems only).
    sensitivity_parameters : tuple of str or None
        The ``[sensitivity] parameters`` names (``antig sensitivity``'s default).
    posture : str
        ``seated`` (the model's seat), ``supine``, ``tilt`` or ``standing``: the legs in
        line with the trunk, from the supine steady state (:func:`antig.posture.problem_dae`);
        ``profile`` is then the acceleration along the body axis, the ``[profile]``
        field times sin(tilt angle).
    lbnp : GProfile or None
        Lower-body negative pressure over time, mmHg (the ``[lbnp]`` section).
    """

    name: str
    description: str
    file: Path
    model: ModelSpec
    fidelity: str
    profile: GProfile
    suit: Any
    pressure_breathing: bool
    t_end_s: float
    dt_s: float
    simulation_table: dict
    settings: Any = None
    maneuver: Any = None
    sensitivity_parameters: tuple | None = None
    posture: str = "seated"
    lbnp: Any = None

    @property
    def problem(self) -> "Problem":
        """The problem itself (what ``OptimizationProblem.problem`` was: one type now)."""
        return self

    @property
    def is_optimisation(self) -> bool:
        """Whether the file asks for an optimisation (it has :attr:`settings`)."""
        return self.settings is not None


def problem_path(name_or_path: str | Path) -> Path:
    """Resolve a problem name (``"ror-7g"``) or a path to a problem file.

    Parameters
    ----------
    name_or_path : str or Path
        An existing file, or the name of a bundled problem (``problems/NAME.toml``,
        with or without ``.toml``).

    Returns
    -------
    Path
        The problem file.

    Raises
    ------
    ProblemFileError
        If neither exists; the message lists the bundled problems.
    """
    p = Path(name_or_path)
    if p.exists():
        return p
    bundled = sorted(x.stem for x in data_dir("problems").glob("*.toml"))
    if len(p.parts) > 1:  # a path (not a bundled name) that does not exist
        raise ProblemFileError(f"problem file {p} not found (bundled problems: {', '.join(bundled)})")
    stem = p.stem if p.suffix == ".toml" else p.name
    candidate = data_dir("problems") / f"{stem}.toml"
    if candidate.exists():
        return candidate
    raise ProblemFileError(
        f"problem {str(name_or_path)!r} not found (not a file, and not one of the bundled "
        f"problems: {', '.join(bundled)})"
    )


def load_problem(name_or_path: str | Path, suit_override: str | None = None,
                 fidelity_override: str | None = None) -> Problem:
    """Read and validate a problem file (and its model).

    Parameters
    ----------
    name_or_path : str or Path
        A bundled problem name or a path.
    suit_override : str, optional
        Replace the file's suit schedule: ``"none"``, ``"standard"`` or a CSV path.
    fidelity_override : str, optional
        Replace the file's fidelity.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemFileError
        For problems in the problem file (naming the file and key).
    antig.model.ModelFileError
        For problems in the model file it names.
    """
    path = problem_path(name_or_path)
    return problem_from_table(path, read_toml(path, ProblemFileError), suit_override, fidelity_override)


def confined(problem_file: Path, ref, where: str) -> Path:
    """A file a problem names, resolved against its folder and confined to it (or to the
    bundled data): a problem file cannot make antig read files elsewhere.

    Parameters
    ----------
    problem_file : Path
        The problem file.
    ref : str or Path
        The path it gives (relative to its folder, or absolute).
    where : str
        The key, for the message (``"key 'model'"``, ``"[suit] key 'schedule'"``).

    Returns
    -------
    Path
        The resolved path (symbolic links followed).

    Raises
    ------
    ProblemFileError
        When the path lies outside the problem's folder and the bundled data.
    """
    folder = Path(problem_file).resolve().parent
    target = (folder / ref).resolve()
    roots = [folder]
    for kind in ("models", "problems"):
        try:
            roots.append(data_dir(kind).resolve())
        except (FileNotFoundError, ValueError):
            pass
    if not any(target == r or r in target.parents for r in roots):
        raise ProblemFileError(f"{problem_file}: {where}: {ref!s} is outside the problem file's folder ({folder}) "
                               "and antig's bundled data; put the file beside the problem")
    return target


def problem_from_table(path: Path, raw: dict, suit_override: str | None = None,
                       fidelity_override: str | None = None, profile_is_guess: bool = False) -> Problem:
    """Validate an already parsed problem table (the file is read once, by the caller).

    Parameters
    ----------
    path : Path
        The problem file the table came from: messages name it, and relative model,
        profile and schedule paths are resolved against its folder.
    raw : dict
        The parsed TOML of the problem.
    suit_override, fidelity_override : str, optional
        As for :func:`load_problem`.
    profile_is_guess : bool
        The profile is only an initial guess (a maneuver problem): a run shorter than it
        is no cause for a warning.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemFileError
        For problems in the table (naming the file and key).
    antig.model.ModelFileError
        For problems in the model file it names.
    """
    path = Path(path)
    top = Section(path, "", raw, ProblemFileError)
    top.only(_TOP_KEYS)
    schema = top.raw("schema", None)
    if schema != SCHEMA:
        top.fail("schema", f"expected {SCHEMA!r}, got {schema!r}")
    name = top.string("name")
    model_ref = top.string("model")
    description = top.string("description", default="")
    local = path.parent / model_ref
    try:
        if local.suffix == ".toml" or len(Path(model_ref).parts) > 1:
            model_file = confined(path, model_ref, "key 'model'")
            if not model_file.exists():
                top.fail("model", f"model file {model_file} not found")
            model = load_model(model_file)
        else:
            model = load_model(model_ref)
    except ModelFileError as exc:
        if "not found" in str(exc) and str(path) not in str(exc):
            raise ModelFileError(f"{path}: key 'model': {exc}") from None
        raise
    if fidelity_override is not None:
        fidelity = fidelity_override
        if fidelity not in FIDELITIES:
            top.fail("fidelity", f"{fidelity!r} is not one of {', '.join(FIDELITIES)}")
    else:
        fidelity = top.string("fidelity", FIDELITIES, default="beat-averaged")

    prof = top.sub("profile")  # the G profile
    if isinstance(prof.table.get("file"), str):
        confined(path, prof.table["file"], "[profile] key 'file'")
    profile = get_profile(prof, base_dir=path.parent)  # its keys are the kind's (antig.profiles.kinds)

    posture, profile, lbnp = _posture_and_lbnp(top, profile, raw, model)

    suit_sec = top.sub("suit", required=False) or Section(path, "suit", {}, ProblemFileError)
    suit_sec.only(_SUIT_KEYS)
    schedule = suit_override or suit_sec.string("schedule", default="none")
    if suit_sec.has("delay_s"):
        # the suit hardware's delay (overrides the model's, for simulation and optimisation)
        delay = suit_sec.number("delay_s", lo=0.0, hi=10.0)
        model = replace(model, suit=replace(model.suit, delay=delay))
    pbg = suit_sec.boolean("pressure_breathing", default=False)
    if schedule in ("none", "standard", "optimize"):
        suit: Any = schedule  # "optimize": antig solve computes it
    else:
        csv_path = Path(schedule)
        if suit_override is None:  # a path in the file (a command-line --suit is the user's own)
            csv_path = confined(path, schedule, "[suit] key 'schedule'")
        if csv_path.suffix.lower() != ".csv":
            suit_sec.fail("schedule", f"{schedule!r} is not 'none', 'standard', 'optimize' or a .csv file")
        try:
            # a time schedule, or a valve table (first column gz) flown on the profile below
            suit = read_suit_file(csv_path, tuple(model.suit.bladders))
        except ValueError as exc:
            raise ProblemFileError(str(exc)) from None

    sim = top.sub("simulation", required=False) or Section(path, "simulation", {}, ProblemFileError)
    sim.only(_SIM_KEYS)
    t_end = sim.number("t_end_s", lo=float(profile.knots[0][0]), hi=3600.0, default=float(profile.duration) + 5.0,
                       lo_open=True)
    dt = sim.number("dt_s", lo=MIN_DT_S, hi=10.0, default=0.05)
    t0 = float(profile.knots[0][0])
    if (t_end - t0) / dt > MAX_SAMPLES:
        sim.fail("dt_s", f"{dt:g} s over {t_end - t0:g} s gives more than {MAX_SAMPLES:.0e} output samples")
    if t_end < float(profile.knots[0][-1]) - 1e-9 and not (profile_is_guess or "maneuver" in raw):
        warnings.warn(f"{path}: [simulation] t_end_s = {t_end:g} s ends before the G profile "
                      f"({float(profile.knots[0][-1]):g} s): the rest of the profile is not simulated", stacklevel=2)
    if isinstance(suit, ValveTable):
        # the law flown on this run's G (knots every 0.01 s, as antig solve re-simulates it)
        suit = suit.schedule(profile, t0, t_end)
    return Problem(
        name=name, description=description, file=path, model=model, fidelity=fidelity,
        profile=profile, suit=suit, pressure_breathing=pbg, t_end_s=t_end, dt_s=dt,
        simulation_table={k: v for k, v in raw.items() if k not in OPTIMIZATION_SECTIONS},
        posture=posture, lbnp=lbnp,
    )


def _posture_and_lbnp(top: Section, profile, raw: dict, model: ModelSpec):
    """The [posture] and [lbnp] sections: (posture kind, the body-axis profile, the LBNP profile)."""
    from . import posture as posture_mod

    kind, lbnp = "seated", None
    sec = top.sub("posture", required=False)
    if sec is not None:
        sec.only(_POSTURE_KEYS)
        kind = sec.string("kind", posture_mod.POSTURES)
        if kind != "seated" and any(k in raw for k in OPTIMIZATION_SECTIONS):
            sec.fail("kind", "an optimisation problem is seated (the pilot's posture)")
        if kind == "tilt":
            if sec.has("t_s"):
                t_a, a = sec.numbers("t_s"), sec.numbers("angle_deg")
                if len(t_a) != len(a) or len(a) < 1 or any(np.diff(t_a) <= 0):
                    sec.fail("t_s", "t_s and angle_deg are lists of equal length, t_s increasing")
            else:
                t_a, a = [float(profile.knots[0][0])], [sec.number("angle_deg", lo=-90.0, hi=90.0)]
            if any(not -90.0 <= v <= 90.0 for v in a):
                sec.fail("angle_deg", "a tilt from the horizontal is within -90..90 deg")
        elif sec.has("angle_deg") or sec.has("t_s"):
            sec.fail("angle_deg", f"posture {kind!r} has no angle (only kind = \"tilt\" has)")
        sec.finish()
        if kind != "seated":
            if not model.legs_straight_heights:
                sec.fail("kind", "the model has no [posture.legs_straight] heights: only the seat")
            if kind == "supine":
                t_a, a = [0.0], [0.0]
            elif kind == "standing":
                t_a, a = [0.0], [90.0]
            profile = posture_mod.body_axis_profile(profile, t_a, a)
    lb = top.sub("lbnp", required=False)
    if lb is not None:
        lk = lb.string("kind", posture_mod.LBNP_KINDS)
        lb.only(_LBNP_KEYS[lk])
        table = {"kind": lk}
        if lk in ("step", "steps"):
            table["positive_pressure"] = lb.boolean("positive_pressure", default=False)
        if lk == "step":
            table.update(mmHg=lb.number("mmHg", lo=-200.0, hi=200.0), duration_s=lb.number("duration_s", lo=0.0, lo_open=True))
        elif lk == "steps":
            table.update(steps_mmHg=lb.numbers("steps_mmHg"), step_s=lb.number("step_s", lo=0.0, lo_open=True))
        elif lk == "ramp":
            table.update(rate_mmHg_per_min=lb.number("rate_mmHg_per_min", lo=0.0, lo_open=True),
                         to_mmHg=lb.number("to_mmHg", lo=-200.0, hi=0.0, default=-100.0))
        start = lb.number("start_s", default=0.0)
        lb.finish()
        try:
            lbnp = posture_mod.lbnp_profile(table, start_s=start)
        except ValueError as exc:
            lb.fail("kind", str(exc))
        if lbnp is not None and any(k in raw for k in OPTIMIZATION_SECTIONS):
            lb.fail("kind", "an optimisation problem has no lower-body negative pressure")
        if lbnp is not None and not model.lbnp_transmission:
            lb.fail("kind", "the model has no [lbnp] section: no region sits in a chamber")
    return kind, profile, lbnp


__all__ += ["ModelFileError", "model_path"]
