"""What to optimise: the optimisation sections of a problem file (``[constraint]``,
``[objective]``, ``[solver]``, ``[maneuver]`` and the suit's bounds), validated into
:class:`OCPSettings` and :class:`ManeuverSettings` (docs/problem-file.md)."""

from __future__ import annotations

import json

from dataclasses import dataclass, replace
from pathlib import Path

from .. import units
from ..datasets import read_toml
from ..problem import (SUIT_OPTIMIZATION_KEYS, SUIT_SIMULATION_KEYS, Problem, ProblemFileError, confined,
                       problem_from_table, problem_path)
from ..schema import Section
from ..simulate import read_suit_csv
from .causal import READY_MAX_KPA
from .constraint import PathConstraint
from .objectives import OBJECTIVE_KINDS

__all__ = ["OCPSettings", "ManeuverSettings", "OptimizationProblem", "is_optimisation", "load_optimization_problem", "optimization_problem_from_table", "read_maneuver",
           "simulation_part", "dump_toml", "SIGNALS", "OBJECTIVES", "OBJECTIVE_UNITS", "TRANSCRIPTIONS",
           "HOMOTOPIES", "INITIAL_GUESSES", "DERIVATIVE_MODES", "KINDS", "SUIT_MODES"]

#: how IPOPT gets the NLP derivatives (Transcription.derivative_options)
DERIVATIVE_MODES = ("auto", "structured", "compiled", "automatic")
SIGNALS = ("p_eye", "p_eye_sys", "p_arch", "p_brain")
#: unit of each objective kind (for the progress line)
OBJECTIVE_UNITS = {k: o.unit for k, o in OBJECTIVE_KINDS.items()}
#: the objective kinds (the registry antig.ocp.objectives)
OBJECTIVES = tuple(OBJECTIVE_KINDS)
TRANSCRIPTIONS = ("collocation", "multiple-shooting")
_CONSTRAINT_KEYS = {"signal", "min_mmHg", "from_s", "above_g"}
_OBJECTIVE_KEYS = {"kind", "smoothness", "smoothness_continuation"}
_SOLVER_KEYS = {"transcription", "intervals", "fidelity", "tol", "max_iter", "derivatives", "homotopy",
                "initial_guess", "mesh_sequence"}
#: [solver] homotopy: "auto" (when a cold solve fails, re-solve through the valve-width
#: homotopy), "valve-width" (always, skipping the direct attempt), "none"
HOMOTOPIES = ("auto", "valve-width", "none")
#: [solver] initial_guess: the suit schedule whose simulation starts a cold solve (or a
#: schedule CSV such as another grid's schedule.csv)
INITIAL_GUESSES = ("standard", "none")
KINDS = ("time-above", "plateau", "integral")
SUIT_MODES = ("given", "co-optimise")
_KEYS = {"kind", "level_g", "smooth_g", "hold_from_s", "hold_to_s", "min_g", "max_g",
         "max_onset_g_per_s", "max_offset_g_per_s", "start_g", "end_g", "suit", "smoothness"}
#: physically sensible G range of the decision (as antig.profiles.G_RANGE)
_G_LIMITS = (-3.0, 15.0)


@dataclass
class OCPSettings:
    """What to optimise (units in the names; pressures of the command in kPa).

    Attributes
    ----------
    signal : str
        The path-constraint signal, a key of ``dae.outputs`` (``"p_eye"``, ``"p_eye_sys"``,
        ``"p_arch"``, ``"p_brain"``), mmHg.
    min_mmHg : float
        Threshold of the path constraint ``signal >= min_mmHg``, mmHg.
    from_s : float or None
        The path constraint holds from this time on, s (a breakpoint of :func:`mesh`);
        None: from t0.
    above_g : float or None
        The path constraint holds only where the profile's G exceeds this value, G; None:
        at any G.
    objective : {"effort", "effort-l1", "peak"}
        Integral of the (bladder-weighted) squared command, kPa^2 s; integral of the
        command, kPa s; or the peak command, kPa (plus 1e-3 of the effort). See the module
        notes.
    smoothness : float
        Weight of the mean integral of (dc/dt)^2 (kPa^2/s) added to the effort (s^2 for
        the "effort" objective).
    bladders : {"shared", "separate"}
        One command for all suit bladders, or one per bladder.
    max_kPa : float
        Command bound 0 <= c <= max_kPa, kPa.
    rate_limit_kPa_per_s : float
        Bound on the command's rate |dc/dt| between interval boundaries, kPa/s.
    delay_s : float or None
        Hardware delay of the suit, s (None: the model's). Not read by the transcription:
        a delay reaches it through the model (``[suit] delay_s`` replaces the suit's delay
        in :func:`antig.problem.load_problem`).
    pressure_breathing : bool
        Pressure breathing for G follows its schedule (the ``pbg`` exogenous samples, or
        its G law when G is a decision); False: no mask pressure.
    transcription : {"collocation", "multiple-shooting"}
        Radau collocation, or multiple shooting (``shooting`` of :func:`collocate`).
    derivatives : {"auto", "structured", "compiled", "automatic"}
        How IPOPT gets the NLP derivatives (:meth:`Transcription.derivative_options`): the
        default of :func:`make_solver`. "auto" is "compiled" when that pays (a C compiler and
        ``COMPILE_FROM_INTERVALS`` intervals or more, or the library already cached),
        else "structured".
    intervals : int
        Number of intervals N.
    tol : float
        IPOPT's convergence tolerance (``ipopt.tol``).
    max_iter : int
        IPOPT's iteration limit (``ipopt.max_iter``).
    homotopy : {"auto", "valve-width", "none"}
        The venous-valve width homotopy of :meth:`antig.ocp.design.ProtectionOCP.solve`:
        when a cold solve fails ("auto"), always ("valve-width") or never ("none").
    mesh_sequence : bool
        A cold solve on ``2 * antig.ocp.design.MESH_SEQUENCE_MIN_INTERVALS`` intervals or more first solves
        the same problem on half the intervals (recursively) and starts from the
        simulation of that optimum's schedule (:meth:`antig.ocp.design.ProtectionOCP.solve`);
        not when ``initial_guess`` is a schedule, which seeds the grid itself.
    initial_guess : "standard" or "none" or SuitSchedule
        The suit schedule whose simulation (states, algebraic variables and commands) is
        the initial guess of a cold solve: the standard G-valve, no suit, or a given
        schedule (``[solver] initial_guess = "FILE.csv"``, e.g. another grid's
        ``schedule.csv``).
    smoothness_continuation : tuple of float
        Larger smoothness weights (s^2 for "effort"), strictly decreasing: a cold solve
        first solves the problem with each of them in turn, each started from the
        re-simulated optimum of the one before, and starts the problem's own weight from
        the last (:meth:`antig.ocp.design.ProtectionOCP.solve`). Empty: solve directly.
    causal : bool
        While G is below ``opening_g``, the commands stay at or below ``ready_kPa``
        (:mod:`antig.ocp.causal`): a schedule a G-valve can fly. False: the optimum may
        inflate ahead of the G it will meet.
    opening_g : float or None
        The valve's opening G of the causal condition, G; None: the model's standard
        valve start (``[suit] valve_start``, 1.5 G in the reference model).
    ready_kPa : float
        The ready pressure of the causal condition, kPa (0 to
        :data:`antig.ocp.causal.READY_MAX_KPA`).
    """

    signal: str = "p_eye"
    min_mmHg: float = 21.0
    from_s: float | None = None
    above_g: float | None = None
    objective: str = "effort"  # "effort" | "effort-l1" | "peak"
    smoothness: float = 1e-3
    bladders: str = "shared"  # or "separate"
    max_kPa: float = 69.0
    rate_limit_kPa_per_s: float = 50.0
    delay_s: float | None = None  # hardware delay of the suit (None: the model's)
    pressure_breathing: bool = False
    transcription: str = "collocation"
    derivatives: str = "auto"  # "auto" | "structured" | "compiled" | "automatic"
    intervals: int = 150
    tol: float = 1e-6
    max_iter: int = 1000
    homotopy: str = "auto"  # "auto" | "valve-width" | "none"
    initial_guess: object = "standard"  # "standard" | "none" | SuitSchedule
    mesh_sequence: bool = False
    smoothness_continuation: tuple[float, ...] = ()
    causal: bool = True
    opening_g: float | None = None
    ready_kPa: float = 0.0

    def causal_opening_g(self, suit) -> float:
        """The opening G of the causal condition: ``opening_g``, or the standard valve's
        start of the model's suit.

        Parameters
        ----------
        suit : antig.model.spec.Suit
            The model's suit.

        Returns
        -------
        float
            G.
        """
        return float(suit.valve_start if self.opening_g is None else self.opening_g)

    @property
    def constraint(self) -> PathConstraint:
        """The path constraint of these settings (signal, threshold and window)."""
        return PathConstraint(self.signal, self.min_mmHg, self.from_s, self.above_g)


def OptimizationProblem(problem: Problem, settings: OCPSettings, maneuver=None) -> Problem:
    """The problem with what to optimise: one :class:`antig.problem.Problem` type for
    simulation and optimisation problems (``settings`` set). Kept for the callers of the
    earlier class of this name.

    Parameters
    ----------
    problem : Problem
        The problem (its simulation part).
    settings : OCPSettings
        What to optimise.
    maneuver : ManeuverSettings, optional
        G(t) as a decision.

    Returns
    -------
    Problem
    """
    return replace(problem, settings=settings, maneuver=maneuver)


def is_optimisation(problem) -> bool:
    """Whether ``problem`` is a loaded problem with what to optimise.

    Parameters
    ----------
    problem : object

    Returns
    -------
    bool
    """
    return isinstance(problem, Problem) and problem.settings is not None


@dataclass(frozen=True)
class ManeuverSettings:
    """The ``[maneuver]`` section, validated (see the module notes).

    Attributes
    ----------
    kind : {"integral", "time-above", "plateau"}
        The maximised quantity: the integral of G (G s), the time with G > ``level_g``
        (s) or a held plateau G (G).
    level_g : float or None
        G level of ``time-above`` (reported for the other kinds when given), G.
    smooth_g : float
        Width of the smooth step of ``time-above``, G.
    hold_from_s, hold_to_s : float or None
        Plateau window, s (``plateau`` only).
    min_g, max_g : float
        Bounds on G(t), G.
    max_onset_g_per_s, max_offset_g_per_s : float
        Rate limits, -max_offset <= dG/dt <= max_onset, G/s.
    start_g : float
        G at the start, G.
    end_g : float or None
        G at the end of the horizon (None: free), G.
    suit : {"given", "co-optimise"}
        Fly the problem's suit, or optimise the suit commands too.
    smoothness : float
        Weight on the mean of (dG/dt)^2 / max_onset^2 (dimensionless).
    """

    kind: str = "integral"
    level_g: float | None = None
    smooth_g: float = 0.1
    hold_from_s: float | None = None
    hold_to_s: float | None = None
    min_g: float = 1.0
    max_g: float = 9.0
    max_onset_g_per_s: float = 6.0
    max_offset_g_per_s: float = 1.0
    start_g: float = 1.0
    end_g: float | None = None
    suit: str = "given"
    smoothness: float = 1e-3


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string: quotes, backslashes and control characters escaped
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} to TOML")


def dump_toml(data: dict) -> str:
    """A minimal TOML writer for problem files (scalars, lists, one level of tables).

    Parameters
    ----------
    data : dict
        Top-level keys with bool, int, float, str or list values, and tables (dicts) of
        such values.

    Returns
    -------
    str
        TOML text: top-level keys first, then one ``[table]`` per dict.

    Raises
    ------
    TypeError
        For a value of another type (or a table nested deeper than one level).
    """
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def simulation_part(path: Path, raw: dict) -> dict:
    """The problem without the optimisation sections, paths made absolute, suit 'none'.

    ``[constraint]``, ``[objective]``, ``[solver]`` and ``[maneuver]`` and the suit's
    optimisation keys are dropped; the suit schedule becomes ``"none"`` except for a
    maneuver flown with a given suit, which keeps it.

    Parameters
    ----------
    path : Path
        The problem file (relative model, profile and schedule paths are resolved against
        its folder).
    raw : dict
        The parsed problem file.

    Returns
    -------
    dict
        A problem table that :func:`antig.problem.problem_from_table` accepts (and
        :func:`dump_toml` writes as ``simulate.toml``).
    """
    sim = {k: v for k, v in raw.items() if k not in ("constraint", "objective", "solver", "maneuver")}
    sim["suit"] = {k: v for k, v in dict(raw.get("suit", {})).items() if k not in SUIT_OPTIMIZATION_KEYS}
    sched = sim["suit"].get("schedule")
    given = "maneuver" in raw and sched != "optimize"  # a maneuver flown with a given suit keeps it
    sim["suit"]["schedule"] = (sched or "none") if given else "none"
    if given and isinstance(sched, str) and sched.lower().endswith(".csv") and not Path(sched).is_absolute():
        sim["suit"]["schedule"] = str((path.parent / sched).resolve())
    model = sim.get("model")
    if isinstance(model, str) and (model.endswith(".toml") or len(Path(model).parts) > 1):
        if not Path(model).is_absolute():
            sim["model"] = str((path.parent / model).resolve())
    prof = dict(sim.get("profile", {})) if isinstance(sim.get("profile"), dict) else sim.get("profile")
    if isinstance(prof, dict) and isinstance(prof.get("file"), str) and not Path(prof["file"]).is_absolute():
        prof["file"] = str((path.parent / prof["file"]).resolve())
        sim["profile"] = prof
    return sim


def load_optimization_problem(path_or_name, intervals: int | None = None,
                              overrides: dict | None = None) -> OptimizationProblem:
    """Read a problem file with optimisation sections (see the module notes).

    ``overrides`` replaces keys of the file before validation, as ``{"section.key": value}``
    (``{"suit.max_psi": 4.0, "constraint.min_mmHg": 25.0, "profile.peak_g": 8.0}``) or
    nested ``{"suit": {"max_psi": 4.0}}``; top-level keys without a dot.

    Parameters
    ----------
    path_or_name : str or Path
        A problem file or a bundled problem name (``"ror-7g"``).
    intervals : int, optional
        Overrides ``[solver] intervals``.
    overrides : dict, optional
        Keys to replace (see above); a quantity given in the other unit (kPa/psi)
        replaces the file's.

    Returns
    -------
    OptimizationProblem
        Command bounds in kPa and kPa/s, threshold in mmHg, times in s.

    Raises
    ------
    ProblemFileError
        Unknown keys or bad values, naming the file and the key.
    """
    path = problem_path(path_or_name)
    return optimization_problem_from_table(path, read_toml(path, ProblemFileError), intervals, overrides)


def optimization_problem_from_table(path: Path, raw: dict, intervals: int | None = None,
                                    overrides: dict | None = None) -> OptimizationProblem:
    """Validate an already parsed problem table with optimisation sections (the file is
    read once, by the caller); the arguments are those of :func:`load_optimization_problem`.

    Parameters
    ----------
    path : Path
        The problem file the table came from (messages name it; relative paths are
        resolved against its folder).
    raw : dict
        The parsed TOML (overrides are applied to a copy).
    intervals : int, optional
        Overrides ``[solver] intervals``.
    overrides : dict, optional
        As for :func:`load_optimization_problem`.

    Returns
    -------
    OptimizationProblem

    Raises
    ------
    ProblemFileError
        Unknown keys or bad values, naming the file and the key.
    """
    path = Path(path)
    raw = dict(raw)
    flat = {}
    for key, val in (overrides or {}).items():
        if isinstance(val, dict):
            flat.update({f"{key}.{k}": v for k, v in val.items()})
        else:
            flat[key] = val
    # the same quantity in the other unit is replaced, not doubled
    other = {"_kPa": "_psi", "_psi": "_kPa", "_kPa_per_s": "_psi_per_s", "_psi_per_s": "_kPa_per_s"}
    for key, val in flat.items():
        if "." not in key:
            raw[key] = val
            continue
        sec, k = key.split(".", 1)
        if not isinstance(raw.get(sec, {}), dict):
            Section(path, sec, {}, ProblemFileError).fail(None, f"override {key!r}: [{sec}] is not a section")
        tab = dict(raw.get(sec, {}))
        for a, b in sorted(other.items(), key=lambda ab: -len(ab[0])):
            if k.endswith(a):
                tab.pop(k[: -len(a)] + b, None)
                break
        tab[k] = val
        raw[sec] = tab
    def section(name: str) -> Section:
        return Section(path, name, raw.get(name, {}), ProblemFileError)

    suit_s, obj_s, sol_s = section("suit"), section("objective"), section("solver")
    suit_s.only(SUIT_OPTIMIZATION_KEYS | SUIT_SIMULATION_KEYS)
    rated = suit_s.number("rated_max_kPa", 0.0, 1e3, default=units.SUIT_RATED_MAX_KPA, lo_open=True)
    suit = suit_s.table
    maneuver = None
    if "maneuver" in raw:
        maneuver = read_maneuver(path, raw["maneuver"], suit.get("schedule", "none"), raw.get("constraint"))
        if "objective" in raw:
            obj_s.fail(None, "not used with [maneuver] (its key 'kind' is the objective)")
    elif suit.get("schedule") != "optimize":
        suit_s.fail("schedule", f"expected \"optimize\" for antig solve, got {suit.get('schedule')!r}")
    if "constraint" not in raw:
        section("constraint").fail(None, "missing section")
    con_s = section("constraint")
    con_s.only(_CONSTRAINT_KEYS)
    obj_s.only(_OBJECTIVE_KEYS)
    sol_s.only(_SOLVER_KEYS)
    con, obj, sol = con_s.table, obj_s.table, sol_s.table

    st = OCPSettings()
    sig = con.get("signal", "p_eye")
    if sig not in SIGNALS:
        con_s.fail("signal", f"{sig!r} is not one of {', '.join(SIGNALS)}")
    st.signal = sig
    if "min_mmHg" not in con:
        con_s.fail("min_mmHg", "missing")
    st.min_mmHg = con_s.number("min_mmHg", -500, 500)
    if "from_s" in con:
        st.from_s = con_s.number("from_s", 0, 3600)
    if "above_g" in con:
        st.above_g = con_s.number("above_g", -20, 20)
    kind = obj.get("kind", "effort")
    if kind not in OBJECTIVES:
        obj_s.fail("kind", f"{kind!r} is not one of {', '.join(OBJECTIVES)}")
    st.objective = kind
    st.smoothness = obj_s.number("smoothness", 0, 1e6, default=1e-3)
    cont = obj.get("smoothness_continuation", [])
    if not isinstance(cont, list):
        obj_s.fail("smoothness_continuation", f"expected a list of smoothness weights (s^2), got {cont!r}")
    cont = [Section(path, "objective", {"smoothness_continuation": w}, ProblemFileError).number(
        "smoothness_continuation", 0, 1e6) for w in cont]
    if any(a <= b for a, b in zip(cont, cont[1:] + [st.smoothness])):
        obj_s.fail("smoothness_continuation", f"{cont} must decrease strictly, to above the problem's smoothness {st.smoothness:g}")
    if cont and maneuver is not None:
        obj_s.fail("smoothness_continuation", "maneuver-limit problems solve their own objective directly")
    st.smoothness_continuation = tuple(cont)
    bl = suit.get("bladders", "shared")
    if bl not in ("shared", "separate"):
        suit_s.fail("bladders", f"{bl!r} is not 'shared' or 'separate'")
    st.bladders = bl
    for base, unit_kpa, unit_psi, default in (("max", "kPa", "psi", 69.0),
                                              ("rate_limit", "kPa_per_s", "psi_per_s", 50.0)):
        k1, k2 = f"{base}_{unit_kpa}", f"{base}_{unit_psi}"
        if k1 in suit and k2 in suit:
            suit_s.fail(k2, f"give {k1!r} or {k2!r}, not both")
        if k2 in suit:
            val = units.convert(suit_s.number(k2, 0, 1e4), "psi", "kPa")
        else:
            val = suit_s.number(k1, 0, 1e4, default=default)
        if base == "max" and val > rated:
            given = k2 if k2 in suit else k1
            hint = (f"; {suit[k2]:g} psi is above any suit: did you mean kPa?" if k2 in suit
                    else f"; did you mean {units.convert(val, 'psi', 'kPa'):.1f} kPa ({val:g} psi)?" if val <= 15.0 * 6.9
                    else "")
            suit_s.fail(given, f"{val:.1f} kPa is above the suit's rated {rated:g} kPa ([suit] rated_max_kPa raises "
                        f"it){hint}")
        setattr(st, "max_kPa" if base == "max" else "rate_limit_kPa_per_s", float(val))
    st.causal = suit_s.boolean("causal", default=True)
    if "opening_g" in suit:
        st.opening_g = suit_s.number("opening_g", 1.0, 9.0)
    st.ready_kPa = suit_s.number("ready_kPa", 0.0, READY_MAX_KPA, default=0.0)
    if maneuver is not None and maneuver.suit == "co-optimise" and st.causal:
        suit_s.fail("causal", "a suit co-optimised with G as a decision cannot be held causal (its commands "
                    "would be bounded by the G the optimiser is choosing): set [suit] causal = false (the "
                    "optimum may then inflate ahead of G) or fly a given suit (schedule = \"standard\")")
    tr = sol.get("transcription", "collocation")
    if tr not in TRANSCRIPTIONS:
        sol_s.fail("transcription", f"{tr!r} is not one of {', '.join(TRANSCRIPTIONS)}")
    st.transcription = tr
    if maneuver is not None and sol.get("initial_guess", "standard") != "standard":
        sol_s.fail("initial_guess", "maneuver-limit problems start from their own guess")
    if maneuver is not None and tr != "collocation":
        sol_s.fail("transcription", f"{tr!r}: maneuver-limit problems use 'collocation'")
    der = sol.get("derivatives", "auto")
    if der not in DERIVATIVE_MODES:
        sol_s.fail("derivatives", f"{der!r} is not one of {', '.join(DERIVATIVE_MODES)}")
    st.derivatives = der
    hom = sol.get("homotopy", "auto")
    if hom not in HOMOTOPIES:
        sol_s.fail("homotopy", f"{hom!r} is not one of {', '.join(HOMOTOPIES)}")
    st.homotopy = hom
    seq = sol.get("mesh_sequence", False)
    if not isinstance(seq, bool):
        sol_s.fail("mesh_sequence", f"{seq!r} is not true or false")
    if maneuver is not None and "mesh_sequence" in sol:
        sol_s.fail("mesh_sequence", "maneuver-limit problems solve on one grid")
    st.mesh_sequence = seq
    guess = sol.get("initial_guess", "standard")
    if not isinstance(guess, str) or not (guess in INITIAL_GUESSES or guess.lower().endswith(".csv")):
        sol_s.fail("initial_guess", f"{guess!r} is not one of {', '.join(INITIAL_GUESSES)} or a .csv schedule")
    st.intervals = sol_s.integer("intervals", 2, 5000, default=150)
    if intervals is not None:
        # an override is checked as the file's value is (the command line's --intervals)
        st.intervals = Section(path, "solver", {"intervals": intervals}, ProblemFileError).integer(
            "intervals", 2, 5000)
    st.tol = sol_s.number("tol", 1e-14, 1.0, default=1e-6)
    st.max_iter = sol_s.integer("max_iter", 1, 100000, default=1000)
    fid = sol.get("fidelity", raw.get("fidelity", "beat-averaged"))
    if fid not in ("beat-averaged", "pulsatile"):
        sol_s.fail("fidelity", f"{fid!r} is not 'beat-averaged' or 'pulsatile'")
    if fid != "beat-averaged" and maneuver is not None:
        sol_s.fail("fidelity", f"{fid!r}: maneuver-limit problems use 'beat-averaged'")
    if fid == "pulsatile" and maneuver is None:
        # the phase clock (antig.ocp.phase) offers these only
        if not OBJECTIVE_KINDS[st.objective].phase_clock:
            obj_s.fail("kind", f"{st.objective!r} is not available on the pulsatile fidelity "
                  "(use 'effort' or 'effort-l1')")
        if st.transcription != "collocation":
            sol_s.fail("transcription", f"{st.transcription!r}: the pulsatile fidelity is "
                  "transcribed by collocation")
        if seq:
            sol_s.fail("mesh_sequence", "the pulsatile fidelity solves on one grid")
        if st.smoothness_continuation:
            obj_s.fail("smoothness_continuation", "the pulsatile fidelity solves its "
                  "objective directly")
    if seq and st.smoothness_continuation:
        obj_s.fail("smoothness_continuation", "give it or [solver] mesh_sequence, not both")
    pbg = suit.get("pressure_breathing", False)
    st.pressure_breathing = bool(pbg) if isinstance(pbg, bool) else pbg

    sim = simulation_part(path, raw)
    sim["fidelity"] = fid
    # the simulation part is validated as a table: the file is read once, with one parser
    prob = problem_from_table(path, sim, profile_is_guess=maneuver is not None)
    if st.from_s is not None and st.from_s >= prob.t_end_s:
        con_s.fail("from_s", f"{st.from_s:g} s is at or after the end of the run ({prob.t_end_s:g} s): "
                   "the constraint would hold nowhere")
    prob = replace(prob, file=path, sensitivity_parameters=_sensitivity_parameters(path, raw))
    st.pressure_breathing = prob.pressure_breathing
    if guess in INITIAL_GUESSES:
        st.initial_guess = guess
    else:
        # a schedule CSV (e.g. another grid's schedule.csv), relative to the problem file
        csv_path = confined(path, guess, "[solver] key 'initial_guess'")
        try:
            st.initial_guess = read_suit_csv(csv_path, tuple(prob.model.suit.bladders))
        except ValueError as exc:
            sol_s.fail("initial_guess", str(exc))
    return replace(prob, settings=st, maneuver=maneuver)


def _sensitivity_parameters(path: Path, raw: dict) -> tuple[str, ...] | None:
    """The ``[sensitivity] parameters`` list (antig sensitivity's default), validated."""
    if "sensitivity" not in raw:
        return None
    sec = Section(path, "sensitivity", raw["sensitivity"], ProblemFileError)
    sec.only({"parameters"})
    names = sec.raw("parameters", None)
    if names is None:
        return None
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        sec.fail("parameters", f"expected a list of parameter names, got {names!r}")
    return tuple(names)


def read_maneuver(path, table, suit_schedule, constraint: dict) -> ManeuverSettings:
    """Validate a ``[maneuver]`` table.

    Parameters
    ----------
    path : Path
        The problem file (for messages).
    table : dict
        The parsed ``[maneuver]`` section.
    suit_schedule : str
        The ``[suit]`` schedule: must be ``"optimize"`` exactly when ``suit =
        "co-optimise"``.
    constraint : dict
        The ``[constraint]`` section (``above_g`` is refused: with G a decision the
        constraint cannot switch on a G level).

    Returns
    -------
    ManeuverSettings

    Raises
    ------
    ProblemFileError
        Naming the file, the section and the key.
    """
    man_s = Section(path, "maneuver", table, ProblemFileError)
    man_s.only(_KEYS)
    kind = table.get("kind")
    if kind not in KINDS:
        man_s.fail("kind", f"{kind!r} is not one of {', '.join(map(repr, KINDS))}")
    lo_g, hi_g = _G_LIMITS
    min_g = man_s.number("min_g", lo_g, hi_g, default=1.0)
    max_g = man_s.number("max_g", lo_g, hi_g, default=9.0)
    if max_g <= min_g:
        man_s.fail("max_g", f"{max_g} must exceed min_g = {min_g}")
    onset = man_s.number("max_onset_g_per_s", 0.0, 100.0, lo_open=True, default=6.0)
    offset = man_s.number("max_offset_g_per_s", 0.0, 100.0, lo_open=True, default=1.0)
    start_g = man_s.number("start_g", min_g, max_g, default=1.0)
    end_g = man_s.number("end_g", min_g, max_g) if "end_g" in table else None
    smoothness = man_s.number("smoothness", 0.0, 1e3, default=1e-3)
    level_g, smooth_g, hold = None, 0.1, (None, None)
    if kind == "time-above" and "level_g" not in table:
        man_s.fail("level_g", "missing (kind 'time-above' maximises the time with G > level_g)")
    if "level_g" in table:  # other kinds: only reported (the exact time above it)
        level_g = man_s.number("level_g", min_g, max_g)
    if kind == "time-above":
        smooth_g = man_s.number("smooth_g", 0.0, 5.0, lo_open=True, default=0.1)
    elif "smooth_g" in table:
        man_s.fail("smooth_g", f"only for kind 'time-above' (kind is {kind!r})")
    if kind == "plateau":
        for k in ("hold_from_s", "hold_to_s"):
            if k not in table:
                man_s.fail(k, "missing (kind 'plateau' holds G on [hold_from_s, hold_to_s])")
        hold = (man_s.number("hold_from_s", 0.0, 3600.0),
                man_s.number("hold_to_s", 0.0, 3600.0))
        if hold[1] <= hold[0]:
            man_s.fail("hold_to_s", f"{hold[1]} must exceed hold_from_s = {hold[0]}")
    else:
        for k in ("hold_from_s", "hold_to_s"):
            if k in table:
                man_s.fail(k, f"only for kind 'plateau' (kind is {kind!r})")
    suit = table.get("suit", "given")
    if suit not in SUIT_MODES:
        man_s.fail("suit", f"{suit!r} is not one of {', '.join(map(repr, SUIT_MODES))}")
    if (suit == "co-optimise") != (suit_schedule == "optimize"):
        need = '"optimize"' if suit == "co-optimise" else '"none", "standard" or a CSV'
        man_s.fail("suit", f"{suit!r} needs [suit] schedule = {need}, got {suit_schedule!r}")
    if isinstance(constraint, dict) and "above_g" in constraint:
        raise ProblemFileError(f"{path}: [constraint] key 'above_g': not allowed with [maneuver] "
                               "(G is a decision); use from_s")
    return ManeuverSettings(kind=kind, level_g=level_g, smooth_g=smooth_g, hold_from_s=hold[0],
                            hold_to_s=hold[1], min_g=min_g, max_g=max_g, max_onset_g_per_s=onset,
                            max_offset_g_per_s=offset, start_g=start_g, end_g=end_g, suit=suit,
                            smoothness=smoothness)
