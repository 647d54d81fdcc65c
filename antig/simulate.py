"""Simulation of a circulation DAE through a G profile with SUNDIALS (via CasADi).

The beat-averaged fidelity is a semi-explicit index-1 DAE and runs on IDAS; the pulsatile
fidelity is an ODE and runs on CVODES (BDF). G(t), the bladder commands (standard G-valve,
schedule or none) and pressure breathing are smooth functions of time substituted into
the DAE before integration. Usage: ``docs/problem-file.md``; the files written:
``docs/outputs.md``.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import casadi as ca
import numpy as np

from . import units
from .atomic import replacing, write_text
from .model import suit as suit_laws
from .model.dae import CirculationDAE
from .model.variants import variant_dae
from .profiles import GProfile

#: pulsatile runs first beat this long (s) at 1 G, without suit, from the mid-diastolic
#: image of the resting state: the beats settle to their periodic state
PULSATILE_WARMUP_S = 10.0

__all__ = [
    "PULSATILE_WARMUP_S",
    "integrator",
    "warmup_integrator",
    "SuitSchedule",
    "suit_output",
    "SimulationResult",
    "simulate",
    "input_expressions",
    "read_suit_csv",
    "read_valve_table",
    "read_suit_file",
    "ValveTable",
    "INFO_COLUMNS",
    "column_name",
]

#: the symptom indicator outputs, in the order they come on a gradual onset
SYMPTOMS = ("pll", "blackout", "gloc")

#: Column suffix of each output unit in trajectory files.
_UNIT_TAGS = {
    "mmHg": "mmHg",
    "mL": "mL",
    "mL/s": "mL_per_s",
    "L/min": "L_per_min",
    "1/min": "per_min",
    "G": "",
    "1": "ratio",
    "kPa": "kPa",
}


def column_name(name: str, unit: str) -> str:
    """Trajectory column for output ``name`` in ``unit`` (``p_eye`` -> ``p_eye_mmHg``).

    Parameters
    ----------
    name : str
        Output name, e.g. ``"p_eye"``, ``"hr"``, ``"suit_abdomen_kPa"``.
    unit : str
        Its unit as in ``CirculationDAE.output_units`` (``"mmHg"``, ``"1/min"``,
        ``"L/min"``, ``"mL"``, ``"kPa"``, ...).

    Returns
    -------
    str
        The column name with the unit tag (``"hr_per_min"``; ``"gz"`` has none, and a
        name that already ends with its tag, ``"suit_abdomen_kPa"``, is the column).
    """
    tag = _UNIT_TAGS[unit]
    if not tag or name.endswith("_" + tag):  # gz; a name that carries its unit (suit_abdomen_kPa)
        return name
    return f"{name}_{tag}"


def suit_output(bladder: str) -> str:
    """The API's name of a bladder's pressure: ``suit_<bladder>_kPa`` (kPa).

    The DAE's own output and state ``suit_<bladder>`` are in the model's mmHg; every result
    hands the bladder pressure to users in kPa under this name, as the files do
    (``trajectory.csv``, ``to_dataframe()``).

    Parameters
    ----------
    bladder : str
        A bladder of the model (``"abdomen"``, ``"thigh"``, ``"calf"``).

    Returns
    -------
    str
        ``"suit_<bladder>_kPa"``.
    """
    return f"suit_{bladder}_kPa"


def _deprecated(old: str, new: str, stacklevel: int) -> None:
    warnings.warn(f"{old!r} (mmHg) is deprecated and goes in the next release: use {new!r} (kPa)",
                  DeprecationWarning, stacklevel=stacklevel + 1)


def _rescaled(profile: GProfile, from_unit: str, to_unit: str) -> GProfile:
    """The same profile with its knot values converted (the same smoothing and label)."""
    t, v = profile.knots
    return GProfile(t, units.convert(v, from_unit, to_unit), smooth_s=profile.smooth_s, label=profile.label)


class SuitSchedule:
    """A prescribed bladder-pressure schedule: one smooth command profile per bladder, in kPa.

    Build one with ``SuitSchedule(bladders_kPa={"abdomen": GProfile(t_s, kPa)})``, from
    knots with :meth:`from_knots`, or from a CSV with :func:`read_suit_csv`.

    Parameters
    ----------
    bladders : dict of str to GProfile, optional
        Deprecated (for one release; DeprecationWarning): the profiles in mmHg, as the
        first positional argument was before. Give ``bladders_kPa`` instead.
    source : str, optional
        Where it came from (a file name or "optimised").
    bladders_kPa : dict of str to GProfile, keyword-only
        Commanded pressure of each bladder, kPa; bladders of the model that are missing
        stay at zero.

    Attributes
    ----------
    bladders_kPa : dict of str to GProfile
        The commands, kPa (read-only mapping).
    source : str
        Where it came from.
    bladders : dict of str to GProfile
        Deprecated (DeprecationWarning): the commands in mmHg; use ``bladders_kPa``.

    Raises
    ------
    TypeError
        When neither or both of ``bladders`` and ``bladders_kPa`` are given.
    """

    __slots__ = ("_kPa", "_mmHg", "source")

    def __init__(self, bladders: Mapping[str, GProfile] | None = None, source: str = "", *,
                 bladders_kPa: Mapping[str, GProfile] | None = None):
        if (bladders is None) == (bladders_kPa is None):
            raise TypeError("SuitSchedule needs bladders_kPa= (profiles in kPa)")
        if bladders is not None:
            _deprecated("SuitSchedule(bladders)", "SuitSchedule(bladders_kPa=...)", 2)
            mmhg = dict(bladders)
            kpa = {b: _rescaled(v, "mmHg", "kPa") for b, v in mmhg.items()}
        else:
            kpa = dict(bladders_kPa)
            mmhg = {b: _rescaled(v, "kPa", "mmHg") for b, v in kpa.items()}
        self._kPa, self._mmHg = kpa, mmhg
        self.source = str(source)

    @classmethod
    def from_knots(cls, t, commands_kPa: Mapping[str, Any], source: str = "",
                   smooth_s: float = 0.025) -> "SuitSchedule":
        """A schedule piecewise-linear between knots, corners smoothed.

        Parameters
        ----------
        t : array_like
            Knot times, s (strictly increasing).
        commands_kPa : dict of str to array_like
            Bladder name -> command at ``t``, kPa.
        source : str, optional
            Recorded as the schedule's source.
        smooth_s : float, optional
            Corner smoothing width, s (default 0.025 s).

        Returns
        -------
        SuitSchedule
        """
        out = cls.__new__(cls)
        kpa, mmhg = {}, {}
        for b, v in commands_kPa.items():
            v = np.asarray(v, dtype=float)
            kpa[b] = GProfile(t, v, smooth_s=smooth_s, label=f"suit {b}")
            mmhg[b] = GProfile(t, units.convert(v, "kPa", "mmHg"), smooth_s=smooth_s, label=f"suit {b}")
        out._kPa, out._mmHg = kpa, mmhg
        out.source = str(source)
        return out

    @property
    def bladders_kPa(self) -> Mapping[str, GProfile]:
        """Commanded pressure of each bladder, kPa."""
        return MappingProxyType(self._kPa)

    @property
    def bladders(self) -> Mapping[str, GProfile]:
        """Deprecated: the commands in mmHg (DeprecationWarning); use :attr:`bladders_kPa`."""
        _deprecated("SuitSchedule.bladders", "SuitSchedule.bladders_kPa", 2)
        return MappingProxyType(self._mmHg)

    def model_command(self, bladder: str) -> GProfile | None:
        """The command of ``bladder`` in the model's unit (mmHg), for the DAE's input
        ``suit_cmd_<bladder>``; ``None`` for a bladder the schedule does not command.

        Parameters
        ----------
        bladder : str

        Returns
        -------
        GProfile or None
        """
        return self._mmHg.get(bladder)

    def __eq__(self, other) -> bool:
        if not isinstance(other, SuitSchedule):
            return NotImplemented
        return self.source == other.source and dict(self._kPa) == dict(other._kPa)

    __hash__ = None

    def __repr__(self) -> str:
        return f"SuitSchedule(bladders_kPa={{{', '.join(map(repr, self._kPa))}}}, source={self.source!r})"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


#: the suit files' informational columns (read, not used: G and time come from the run)
INFO_COLUMNS = ("gz", "t_from_onset_s")


def _read_rows(path: Path, what: str):
    if not path.is_file():
        raise ValueError(f"{path}: {what} file not found")
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            # keep each row's line number in the file (comments and blank lines skipped)
            rows = [(n, r) for n, r in enumerate(csv.reader(fh), start=1) if r and not r[0].startswith("#")]
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"{path}: not a CSV text file ({type(exc).__name__})") from None
    if not rows:
        raise ValueError(f"{path}: empty {what}")
    return rows


def _pressure_columns(path: Path, head_line: int, header: list[str], first: int,
                      bladders: tuple[str, ...] | None) -> dict[str, dict[str, int]]:
    """bladder -> unit -> column index of the command columns ``suit_<bladder>_cmd_kPa`` /
    ``_cmd_psi`` (or, deprecated, ``suit_<bladder>_kPa`` / ``_psi``) from column ``first``
    on; informational columns (:data:`INFO_COLUMNS`) are skipped."""
    columns: dict[str, dict[str, int]] = {}
    old = []
    for j, h in enumerate(header[first:], start=first):
        if h in INFO_COLUMNS:
            if columns:
                raise ValueError(f"{path}: line {head_line}: column {j + 1} ({h}) must come before the command columns")
            continue
        unit = next((u for u in ("kPa", "psi") if h.startswith("suit_") and h.endswith("_" + u)), None)
        if unit is None:
            raise ValueError(f"{path}: line {head_line}: column {j + 1} is not suit_<bladder>_cmd_kPa or "
                             "suit_<bladder>_cmd_psi")
        b = h[len("suit_"):-len(unit) - 1]
        if b.endswith("_cmd"):
            b = b[:-len("_cmd")]
        else:
            old.append(h)
        if bladders is not None and b not in bladders:
            raise ValueError(f"{path}: line {head_line}: unknown bladder {b!r}; the model has {', '.join(bladders)}")
        if unit in columns.setdefault(b, {}):
            raise ValueError(f"{path}: line {head_line}: a command column of bladder {b!r} in {unit} appears twice")
        columns[b][unit] = j
    if not columns:
        raise ValueError(f"{path}: line {head_line}: no suit_<bladder>_cmd_kPa column")
    if old:
        warnings.warn(f"{path}: the column name(s) {', '.join(old)} are deprecated: the commands are "
                      "suit_<bladder>_cmd_kPa / _cmd_psi (the next release refuses the old names)",
                      DeprecationWarning, stacklevel=3)
    return columns


def _numeric_rows(path: Path, rows, header, columns, rated_max_kPa: float, key_name: str):
    """[key, *commands in kPa] per data row, validated (the key column first)."""
    info = {j for j, h in enumerate(header) if h in INFO_COLUMNS}
    data = []
    for lineno, r in rows[1:]:
        if len(r) != len(header):
            raise ValueError(f"{path}: line {lineno}: expected {len(header)} cells, got {len(r)}")
        try:
            vals = [float(c) for c in r]
        except ValueError:
            bad = next(j for j, c in enumerate(r) if not _is_number(c))
            raise ValueError(f"{path}: line {lineno}: column {bad + 1} is not a number") from None
        if not all(math.isfinite(v) for j, v in enumerate(vals) if j not in info or j == 0):
            raise ValueError(f"{path}: line {lineno}: non-finite value")
        if data and vals[0] <= data[-1][0]:
            raise ValueError(f"{path}: line {lineno}: {key_name} {vals[0]} does not increase")
        kpa = []
        for b, cols in columns.items():
            v = {u: (vals[j] if u == "kPa" else float(units.convert(vals[j], "psi", "kPa"))) for u, j in cols.items()}
            if any(x < 0 for x in v.values()):
                raise ValueError(f"{path}: line {lineno}: negative suit pressure")
            if any(x > rated_max_kPa for x in v.values()):
                u = next(u for u, x in v.items() if x > rated_max_kPa)
                hint = " (kPa numbers under a _psi header?)" if u == "psi" and vals[cols[u]] <= rated_max_kPa else ""
                raise ValueError(f"{path}: line {lineno}: {header[cols[u]]} {vals[cols[u]]:g} {u} is above any suit's "
                                 f"rated {rated_max_kPa:g} kPa{hint}")
            if len(v) == 2 and abs(v["kPa"] - v["psi"]) > 1e-4 * max(1.0, v["kPa"]):
                raise ValueError(f"{path}: line {lineno}: the kPa and psi commands of bladder {b!r} disagree")
            kpa.append(v.get("kPa", v.get("psi")))
        data.append([vals[0], *kpa])
    if len(data) < 2:
        raise ValueError(f"{path}: a {key_name} table needs at least 2 rows")
    return np.array(data)


def read_suit_csv(path: str | Path, bladders: tuple[str, ...] | None = None,
                  rated_max_kPa: float = units.SUIT_RATED_MAX_KPA) -> SuitSchedule:
    """Read a suit schedule CSV: ``t_s``, optionally ``t_from_onset_s`` and ``gz``, then the
    commands per bladder.

    Command columns are ``suit_<bladder>_cmd_kPa`` or ``suit_<bladder>_cmd_psi``, gauge
    (relative to cabin pressure); both may be given, as ``antig solve`` exports them: they
    must then agree to 1e-4 kPa, the exports' rounding. The names without ``_cmd``
    (``suit_<bladder>_kPa``) are read with a DeprecationWarning. ``t_from_onset_s`` and
    ``gz`` are informational and ignored (time runs from the run's start, ``t_s``; G comes
    from the problem's profile).

    Parameters
    ----------
    path : str or Path
    bladders : tuple of str, optional
        The model's bladders: a column for another bladder is an error.
    rated_max_kPa : float, optional
        Highest accepted pressure, kPa (default the rated 103.4 kPa, 15 psi, of any suit):
        larger numbers are unit mistakes.

    Returns
    -------
    SuitSchedule
        The commands in kPa (``bladders_kPa``), smoothed piecewise-linear between rows.

    Raises
    ------
    ValueError
        For a missing file, a bad header, a non-numeric cell, non-increasing times, a
        negative pressure or kPa and psi columns that disagree; the message names the
        file and the line.
    """
    path = Path(path)
    rows = _read_rows(path, "suit schedule")
    head_line, header = rows[0][0], [h.strip() for h in rows[0][1]]
    if header[0] != "t_s" or len(header) < 2:
        # the header itself is not echoed: an error never repeats a file's contents
        raise ValueError(f"{path}: line {head_line}: the header must be t_s[,t_from_onset_s][,gz],"
                         f"suit_<bladder>_cmd_kPa,... (its first of {len(header)} column(s) is not t_s)")
    columns = _pressure_columns(path, head_line, header, 1, bladders)
    arr = _numeric_rows(path, rows, header, columns, rated_max_kPa, "time")
    return SuitSchedule.from_knots(arr[:, 0], {b: arr[:, k + 1] for k, b in enumerate(columns)}, str(path))


@dataclass(frozen=True)
class ValveTable:
    """A G-valve law: commanded pressure per bladder as a function of G, linear between the
    table's rows, held above the last and zero below the first.

    Attributes
    ----------
    gz : numpy.ndarray
        G of the rows, increasing.
    commands_kPa : dict of str to numpy.ndarray
        Command of each bladder at those G, kPa gauge.
    source : str
        The file it came from.
    """

    gz: np.ndarray
    commands_kPa: Mapping[str, np.ndarray]
    source: str = ""

    def commands(self, gz) -> dict[str, np.ndarray]:
        """The law's command of each bladder at G ``gz``, kPa.

        Parameters
        ----------
        gz : array_like
            G.

        Returns
        -------
        dict of str to numpy.ndarray
        """
        g = np.asarray(gz, dtype=float)
        return {b: np.interp(g, self.gz, c, left=0.0) for b, c in self.commands_kPa.items()}

    def schedule(self, profile: GProfile, t0: float, t_end: float, dt: float = 0.01) -> SuitSchedule:
        """The law flown on ``profile``: a time schedule with knots every ``dt`` s.

        Parameters
        ----------
        profile : GProfile
            G(t).
        t0, t_end : float
            The run, s.
        dt : float
            Knot step, s (0.01 s: the re-simulation grid of ``antig solve``).

        Returns
        -------
        SuitSchedule
        """
        n = int(round((t_end - t0) / dt))
        t = t0 + dt * np.arange(n + 1)
        if t[-1] < t_end - 1e-9:
            t = np.append(t, t_end)
        return SuitSchedule.from_knots(t, self.commands(profile(t)), f"valve table {self.source}")


def read_valve_table(path: str | Path, bladders: tuple[str, ...] | None = None,
                     rated_max_kPa: float = units.SUIT_RATED_MAX_KPA) -> ValveTable:
    """Read a valve table CSV (``valve_table.csv`` of ``antig solve``): ``gz``, then the
    commands ``suit_<bladder>_cmd_kPa`` / ``_cmd_psi`` (gauge) at those G.

    Parameters
    ----------
    path : str or Path
    bladders : tuple of str, optional
        The model's bladders.
    rated_max_kPa : float, optional
        Highest accepted pressure, kPa.

    Returns
    -------
    ValveTable

    Raises
    ------
    ValueError
        As :func:`read_suit_csv` (G must increase).
    """
    path = Path(path)
    rows = _read_rows(path, "valve table")
    head_line, header = rows[0][0], [h.strip() for h in rows[0][1]]
    if header[0] != "gz" or len(header) < 2:
        raise ValueError(f"{path}: line {head_line}: the header must be gz,suit_<bladder>_cmd_kPa,...")
    columns = _pressure_columns(path, head_line, header, 1, bladders)
    arr = _numeric_rows(path, rows, header, columns, rated_max_kPa, "G")
    return ValveTable(arr[:, 0], {b: arr[:, k + 1] for k, b in enumerate(columns)}, str(path))


def read_suit_file(path: str | Path, bladders: tuple[str, ...] | None = None,
                   rated_max_kPa: float = units.SUIT_RATED_MAX_KPA) -> SuitSchedule | ValveTable:
    """A suit schedule (first column ``t_s``) or a valve table (first column ``gz``).

    Parameters
    ----------
    path : str or Path
    bladders : tuple of str, optional
    rated_max_kPa : float, optional

    Returns
    -------
    SuitSchedule or ValveTable

    Raises
    ------
    ValueError
        From :func:`read_suit_csv` or :func:`read_valve_table`.
    """
    path = Path(path)
    rows = _read_rows(path, "suit schedule")
    first = rows[0][1][0].strip() if rows[0][1] else ""
    if first == "gz":
        return read_valve_table(path, bladders, rated_max_kPa)
    return read_suit_csv(path, bladders, rated_max_kPa)


def input_expressions(dae: CirculationDAE, profile: GProfile, suit: Any = "none",
                      pressure_breathing: bool = False, t=None, lbnp: GProfile | None = None,
                      neck: GProfile | None = None) -> ca.SX:
    """The DAE inputs u(t) as a CasADi expression of time.

    Parameters
    ----------
    dae : CirculationDAE
    profile : GProfile
        G(t).
    suit : {"none", "standard"} or SuitSchedule
        Bladder commands: zero, the standard G-valve of the model, or a schedule.
    pressure_breathing : bool
        Whether pressure breathing for G follows its schedule.
    t : casadi.SX, optional
        The time symbol (default ``dae.t``).
    lbnp : GProfile, optional
        Lower-body negative pressure over time, mmHg (<= 0); default none.
    neck : GProfile, optional
        Neck-chamber pressure over time, mmHg gauge (suction < 0); default none.

    Returns
    -------
    casadi.SX
        Column of inputs ordered as ``dae.u_names``.

    Raises
    ------
    ValueError
        For a suit other than ``"none"``, ``"standard"`` or a SuitSchedule.
    """
    t = dae.t if t is None else t
    gz = profile(t)
    spec = dae.spec
    u = []
    for name in dae.u_names:
        if name == "gz":
            u.append(gz)
        elif name.startswith("suit_cmd_"):
            b = name[len("suit_cmd_"):]
            if isinstance(suit, SuitSchedule):
                cmd = suit.model_command(b)  # the DAE's input is in mmHg
                u.append(cmd(t) if cmd is not None else ca.SX(0))
            elif suit == "standard":
                u.append(suit_laws.standard_valve(spec.suit, gz))
            elif suit == "none":
                u.append(ca.SX(0))
            else:
                raise ValueError(f"unknown suit {suit!r}: use 'none', 'standard' or a SuitSchedule")
        elif name == "pbg":
            u.append(suit_laws.pressure_breathing(spec.suit, gz) if pressure_breathing else ca.SX(0))
        elif name == "lbnp":
            u.append(lbnp(t) if lbnp is not None else ca.SX(0))
        elif name == "neck":
            u.append(neck(t) if neck is not None else ca.SX(0))
    return ca.vertcat(*u)


class _Outputs(dict):
    """A result's outputs (or their units) by name, where the bladder pressures' old mmHg
    names ``suit_<bladder>`` still answer for one release, with a DeprecationWarning naming
    ``suit_<bladder>_kPa``. They are not keys (``in``, iteration and ``get`` see only the
    new names)."""

    def __init__(self, data, renamed: dict[str, tuple[str, Any]]):
        super().__init__(data)
        #: old name -> (new name, the old value in mmHg)
        self.renamed = renamed

    def old(self, key: str, stacklevel: int):
        new, value = self.renamed[key]
        _deprecated(key, new, stacklevel + 1)
        return value

    def __missing__(self, key):
        if key in self.renamed:
            return self.old(key, 2)
        raise KeyError(key)


@dataclass
class SimulationResult:
    """Trajectories of a simulation, on its output grid.

    Every output of the DAE is here under its name, in the DAE's unit, except the bladder
    pressures: the DAE's ``suit_<bladder>`` (mmHg) is ``suit_<bladder>_kPa``, in kPa
    (:func:`suit_output`), as in ``trajectory.csv``. ``result["suit_<bladder>"]`` still
    gives mmHg for one release, with a DeprecationWarning.

    Attributes
    ----------
    t : numpy.ndarray
        Time, s.
    outputs : dict of str to numpy.ndarray
        Every named output (units in ``units``; bladder pressures ``suit_<bladder>_kPa``
        in kPa).
    units : dict of str to str
    x, z : numpy.ndarray
        States (n_t x n_x) and algebraic variables, in model units (``dae.x_units``:
        the bladder states ``suit_<bladder>`` in mmHg).
    dae : CirculationDAE
    info : dict
        Fidelity, integrator, wall time, profile, suit, ...
    """

    t: np.ndarray
    outputs: dict[str, np.ndarray]
    units: dict[str, str]
    x: np.ndarray
    z: np.ndarray
    dae: CirculationDAE
    info: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        """An output by name (``result["p_eye"]``, ``result["suit_abdomen_kPa"]``), in
        ``units[name]``.

        Raises
        ------
        KeyError
            For an unknown name (the message lists the outputs).
        """
        return self._output(name, 2)

    def _output(self, name: str, stacklevel: int) -> np.ndarray:
        out = self.outputs
        if name in out:
            return out[name]
        if isinstance(out, _Outputs) and name in out.renamed:
            return out.old(name, stacklevel + 1)
        raise KeyError(f"no output {name!r}; outputs: {', '.join(out)}")

    def beat_average(self, name: str) -> np.ndarray:
        """Moving average of an output over one cardiac cycle (pulsatile runs).

        For a beat-averaged run it returns the output unchanged.

        Parameters
        ----------
        name : str
            An output name.

        Returns
        -------
        numpy.ndarray
            Shape ``(n_t,)``, in the output's unit: the trailing mean over one beat
            (60 / hr seconds; over the first beat at the start of the run).

        Raises
        ------
        KeyError
            For an unknown output name.
        """
        y = self._output(name, 2)
        if self.dae.fidelity != "pulsatile":
            return y
        period = 60.0 / self.outputs["hr"]
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(self.t))])
        out = np.empty_like(y)
        for k, tk in enumerate(self.t):
            t0 = tk - period[k]
            if t0 < self.t[0]:
                t0 = self.t[0]
                t1 = min(self.t[0] + period[k], self.t[-1])
            else:
                t1 = tk
            c0, c1 = np.interp([t0, t1], self.t, cum)
            out[k] = (c1 - c0) / (t1 - t0) if t1 > t0 else y[k]
        return out

    def summary(self) -> dict[str, float]:
        """Scalar summary: minima of head-level pressures, heart-rate and output extremes,
        eye-level systolic pressure against the intraocular pressure and the symptoms.

        Returns
        -------
        dict of str to float, str or None
            ``min_p_eye_mmHg`` and ``t_min_p_eye_s``, ``min_p_brain_mmHg``,
            ``min_p_arch_mmHg``, ``min_co_L_per_min`` and ``rest_co_L_per_min`` (all of
            :meth:`beat_average`), ``max_hr_per_min``, ``max_gz`` (G),
            ``max_leg_pooling_mL`` (largest rise of the thigh and calf venous volume) and
            ``blood_volume_drift_rel`` (largest relative change of the circulating
            volume, dimensionless); with a head model also ``min_p_eye_sys_mmHg``,
            ``t_min_p_eye_sys_s``, ``iop_mmHg``, ``time_p_eye_sys_below_iop_s`` and, per
            symptom of :data:`SYMPTOMS`, ``t_<symptom>_s`` and ``g_at_<symptom>`` (None when
            not reached), ``first_symptom`` and ``g_at_first_symptom``.
        """
        p_eye = self.beat_average("p_eye")
        p_brain = self.beat_average("p_brain")
        k = int(np.argmin(p_eye))
        co = self.beat_average("co")
        return {**{
            "min_p_eye_mmHg": float(p_eye[k]),
            "t_min_p_eye_s": float(self.t[k]),
            "min_p_brain_mmHg": float(p_brain.min()),
            "min_p_arch_mmHg": float(self.beat_average("p_arch").min()),
            "max_hr_per_min": float(self.outputs["hr"].max()),
            "min_co_L_per_min": float(co.min()),
            "rest_co_L_per_min": float(co[0]),
            "max_gz": float(self.outputs["gz"].max()),
            "max_leg_pooling_mL": self._leg_pooling(),
            "blood_volume_drift_rel": float(
                np.abs(self.outputs["circulating_volume"] - self.outputs["circulating_volume"][0]).max()
                / self.outputs["circulating_volume"][0]
            ),
        }, **self._vision_and_symptoms()}

    def _vision_and_symptoms(self) -> dict:
        """Eye-level systolic pressure against the intraocular pressure, and the symptoms'
        onsets (first sample with the indicator on; the G there): what a physiologist reads
        off a gradual onset."""
        out: dict = {}
        gz, t = self.outputs["gz"], self.t
        if "p_eye_sys" in self.outputs:
            y = np.asarray(self.outputs["p_eye_sys"], dtype=float)
            k = int(np.argmin(y))
            out.update({"min_p_eye_sys_mmHg": float(y[k]), "t_min_p_eye_sys_s": float(t[k])})
            if "iop" in self.outputs:
                iop = float(self.outputs["iop"][0])
                dt = np.diff(t)
                below = (y[:-1] < iop) & (y[1:] < iop)  # whole grid steps below
                out.update({"iop_mmHg": iop, "time_p_eye_sys_below_iop_s": float(dt[below].sum())})
        first, t_first = None, np.inf
        for s in SYMPTOMS:
            if s not in self.outputs:
                continue
            on = np.flatnonzero(np.asarray(self.outputs[s]) >= 0.5)
            t_s, g_s = (float(t[on[0]]), float(gz[on[0]])) if on.size else (None, None)
            out.update({f"t_{s}_s": t_s, f"g_at_{s}": g_s})
            if t_s is not None and t_s < t_first:
                first, t_first = s, t_s
        if any(s in self.outputs for s in SYMPTOMS):
            out.update({"first_symptom": first,
                        "g_at_first_symptom": None if first is None else out[f"g_at_{first}"]})
        return out

    def _leg_pooling(self) -> float:
        """Largest increase (mL) of the summed venous volume of thigh and calf compartments."""
        legs = [n for n, c in self.dae.spec.compartments.items() if c.kind == "vein" and c.region in ("thigh", "calf")]
        if not legs:
            return 0.0
        v = sum(self.outputs[f"V_{n}"] for n in legs)
        return float((v - v[0]).max())

    def columns(self) -> list[tuple[str, np.ndarray]]:
        """Trajectory columns: ``t_s``, ``gz``, then every output with its unit tag.

        Suit pressures are in kPa (``suit_<bladder>_kPa``, the outputs of that name).

        Returns
        -------
        list of tuple of (str, numpy.ndarray)
            Column name and its values, shape ``(n_t,)`` each, in the order of
            ``trajectory.csv``.
        """
        cols = [("t_s", self.t), ("gz", self.outputs["gz"])]
        for name, y in self.outputs.items():
            if name == "gz":
                continue
            unit = self.units[name]
            if name.startswith("suit_") and unit == "mmHg":
                cols.append((column_name(name, "kPa"), units.convert(y, "mmHg", "kPa")))
            else:
                cols.append((column_name(name, unit), y))
        return cols

    def write(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``trajectory.csv`` and ``summary.json`` into ``out_dir`` (atomically).

        Parameters
        ----------
        out_dir : str or Path
            Output directory (created); existing files of those names are replaced.

        Returns
        -------
        dict of str to Path
            ``"trajectory"`` and ``"summary"``: the written files.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        cols = self.columns()
        traj = out / "trajectory.csv"
        with replacing(traj, newline="") as fh:
            w = csv.writer(fh)
            w.writerow([c for c, _ in cols])
            data = np.column_stack([v for _, v in cols])
            for row in data:
                w.writerow([f"{v:.10g}" for v in row])
        summ = write_text(out / "summary.json", json.dumps({**self.summary(), "info": self.info}, indent=2))
        return {"trajectory": traj, "summary": summ}

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write what ``antig simulate --out`` writes: trajectory.csv, summary.json and
        simulation.png (:func:`antig.load_result` reads the folder back).

        Parameters
        ----------
        out_dir : str or Path
            Output directory (created); existing files of those names are replaced.

        Returns
        -------
        dict of str to Path
            ``"trajectory"``, ``"summary"`` and ``"plot"``: the written files.
        """
        files = self.write(out_dir)
        self.plot(Path(out_dir) / "simulation.png")
        files["plot"] = Path(out_dir) / "simulation.png"
        return files

    def plot(self, path: str | Path | None = None, **options):
        """The physiologist's figure (:func:`antig.plots.plot_simulation`); it shows inline
        in Jupyter.

        Parameters
        ----------
        path : str or Path, optional
            Also write it there as a PNG.
        **options
            Passed to :func:`antig.plots.plot_simulation` (``title``, ``threshold_mmHg``,
            ``compare``, ...).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from .plots import plot_simulation

        return plot_simulation(self, path, **options)

    def to_dataframe(self):
        """The trajectory as a pandas DataFrame: the columns of trajectory.csv, units in the
        names (suit pressures in kPa). Needs pandas (``pip install "antig[dataframe]"``).

        Returns
        -------
        pandas.DataFrame
        """
        from .results import to_dataframe

        return to_dataframe(self.columns())

    def __repr__(self) -> str:
        from .results import short_repr

        lines = [f"{self.info.get('fidelity', self.dae.fidelity if self.dae is not None else '?')}; "
                 f"{len(self.t)} samples, t = {self.t[0]:g} .. {self.t[-1]:g} s; {len(self.outputs)} outputs"]
        try:
            s = self.summary()
            lines.append(f"min eye-level pressure {s['min_p_eye_mmHg']:.1f} mmHg at {s['t_min_p_eye_s']:.2f} s; "
                         f"max heart rate {s['max_hr_per_min']:.0f} /min; min cardiac output "
                         f"{s['min_co_L_per_min']:.2f} L/min; max {s['max_gz']:.2f} G")
        except (KeyError, ValueError, AttributeError):  # a result without the standard outputs
            pass
        return short_repr("SimulationResult", lines)


def simulate(
    dae: CirculationDAE,
    profile: GProfile,
    suit: Any = "none",
    pressure_breathing: bool = False,
    t_end: float | None = None,
    dt: float = 0.05,
    rtol: float = 1e-8,
    atol: float = 1e-8,
    x0: np.ndarray | None = None,
    p: np.ndarray | None = None,
    warmup_s: float | None = None,
    lbnp: GProfile | None = None,
    neck: GProfile | None = None,
    params: dict[str, float] | None = None,
) -> SimulationResult:
    """Simulate ``dae`` through the G profile from its resting state.

    Parameters
    ----------
    dae : CirculationDAE
    profile : GProfile
        G(t); the simulation starts at the profile's first knot.
    suit : {"none", "standard"} or SuitSchedule or ValveTable
        Bladder commands: none, the standard G-valve (1.5 psi/G from 1.5 G, at most
        10 psi), a schedule (commands in kPa: :class:`SuitSchedule`, :func:`read_suit_csv`)
        or a valve table flown on ``profile`` (:class:`ValveTable`, :func:`read_valve_table`).
    pressure_breathing : bool
        Pressure breathing for G (mask pressure in mmHg, from the model file's suit
        section) on or off.
    t_end : float, optional
        End time, s (default: the profile's last knot + 5 s).
    dt : float
        Output grid step, s (pulsatile runs need <= 0.01 s to resolve beats).
    rtol, atol : float
        Integrator tolerances, relative and absolute (states in model units: volumes in
        mL, flows in mL/s, pressures in mmHg).
    x0 : numpy.ndarray, optional
        Initial state (default: the resting state at the parameter values).
    p : numpy.ndarray, optional
        The whole parameter vector (default: the nominal one). Without ``x0``, the
        entries that differ from ``dae.p_values`` are a parameter change, as ``params``
        (a set point or reference among them is held at its value).
    warmup_s : float, optional
        Pulsatile runs first beat this long at 1 G to reach their periodic state
        (default :data:`PULSATILE_WARMUP_S`); ignored for the beat-averaged fidelity.
    lbnp : GProfile, optional
        Lower-body negative pressure over time, mmHg (<= 0, the input ``lbnp``; a
        model's ``[lbnp]`` section says which regions it reaches); default none.
    neck : GProfile, optional
        Neck-chamber pressure over time, mmHg gauge (suction < 0, the input ``neck``;
        the model's ``[reflex]`` transmission fractions say how much reaches the carotid
        sinus); default none.
    params : dict of str to float, optional
        New model parameter values by name of ``dae.p_names`` (model units): a different
        pilot, whose resting state, baroreflex set point and resting references are
        recomputed (:func:`antig.model.variants.variant_dae`, the one meaning of a
        parameter change). Not with ``p``.

    Returns
    -------
    SimulationResult
        Outputs on the grid t0, t0 + dt, ..., t_end (s): pressures in mmHg except the
        bladder pressures ``suit_<bladder>_kPa`` in kPa, heart rate in 1/min, cardiac
        output in L/min, volumes in mL, flows in mL/s, G in G (``result.units`` names each).

    Raises
    ------
    ValueError
        If ``t_end`` is not after the profile start or ``dt`` is not positive.
    """
    t0 = float(profile.knots[0][0])
    t_end = float(profile.duration + 5.0) if t_end is None else float(t_end)
    if not t_end > t0:
        raise ValueError(f"t_end ({t_end} s) must be after the profile start ({t0} s)")
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")
    if params is not None and p is not None:
        raise ValueError("give params (by name) or p (the whole vector), not both")
    if isinstance(suit, ValveTable):  # a G-valve law, flown on this profile
        suit = suit.schedule(profile, t0, t_end)
    if p is not None and x0 is None:
        p = np.asarray(p, dtype=float)
        if p.shape != dae.p_values.shape:
            raise ValueError(f"p has shape {p.shape}; the DAE has {dae.p_values.size} parameters ({', '.join(dae.p_names)})")
        params = {n: float(v) for n, v, v0 in zip(dae.p_names, p, dae.p_values) if v != v0}
        p = None
    if params:
        dae = variant_dae(dae, params)
    p_val = dae.p_values if p is None else np.asarray(p, dtype=float)
    x_start = dae.x_rest if x0 is None else np.asarray(x0, dtype=float)
    z_start = dae.z_rest
    started = time.perf_counter()
    if dae.fidelity == "pulsatile":
        warm = PULSATILE_WARMUP_S if warmup_s is None else float(warmup_s)
        if warm > 0:
            x_start = np.array(warmup_integrator(dae, warm, rtol, atol)(x0=x_start, p=p_val)["xf"])[:, -1]
            # keep the phase so that the run starts in mid-diastole of a beat
    n = int(round((t_end - t0) / dt))
    grid = t0 + dt * np.arange(n + 1)
    if grid[-1] < t_end - 1e-9:
        grid = np.append(grid, t_end)
    X, Z = _integrate(dae, profile, suit, pressure_breathing, grid, x_start, z_start, p_val, rtol, atol, lbnp, neck)
    u_fun = ca.Function("u", [dae.t], [input_expressions(dae, profile, suit, pressure_breathing, lbnp=lbnp, neck=neck)])
    U = np.array(u_fun.map(len(grid))(grid)).T
    names = list(dae.outputs)
    yf = dae.output_function(names).map(len(grid))
    Y = np.array(yf(grid, X.T, Z.T if Z.size else ca.DM(0, len(grid)), U.T, np.tile(p_val[:, None], len(grid))))
    outputs, unit_map, renamed_y, renamed_u = {}, {}, {}, {}
    suit_names = {f"suit_{b}": suit_output(b) for b in dae.spec.suit.bladders}
    for k, nm in enumerate(names):
        unit = dae.output_units[nm]
        if nm in suit_names and unit == "mmHg":  # the API's bladder pressures are in kPa
            new = suit_names[nm]
            outputs[new], unit_map[new] = units.convert(Y[k, :], "mmHg", "kPa"), "kPa"
            renamed_y[nm], renamed_u[nm] = (new, Y[k, :]), (new, unit)
        else:
            outputs[nm], unit_map[nm] = Y[k, :], unit
    vol_idx = [k for k, nm in enumerate(dae.x_names) if nm.startswith("V_")]
    outputs["circulating_volume"] = X[:, vol_idx].sum(axis=1)
    unit_map["circulating_volume"] = "mL"
    outputs, unit_map = _Outputs(outputs, renamed_y), _Outputs(unit_map, renamed_u)
    info = {
        "fidelity": dae.fidelity,
        "integrator": "idas" if dae.z.numel() else "cvodes",
        "model": dae.spec.name,
        "profile": profile.describe(),
        "suit": suit if isinstance(suit, str) else f"schedule {suit.source}",
        "pressure_breathing": bool(pressure_breathing),
        "lbnp": "none" if lbnp is None else lbnp.describe(),
        "neck": "none" if neck is None else neck.describe(),
        "wall_time_s": time.perf_counter() - started,
        "rtol": rtol,
        "atol": atol,
    }
    return SimulationResult(grid, outputs, unit_map, X, Z, dae, info)


def integrator(dae, profile, suit, pbg, grid, rtol: float, atol: float, lbnp: GProfile | None = None,
               neck: GProfile | None = None) -> ca.Function:
    """The SUNDIALS integrator of a run: IDAS for the beat-averaged DAE, CVODES for the
    pulsatile ODE (steps of at most 10 ms, so that no beat is stepped over).

    Parameters
    ----------
    dae : CirculationDAE
    profile : GProfile
        G(t).
    suit : {"none", "standard"} or SuitSchedule
        Bladder commands.
    pbg : bool
        Pressure breathing on or off.
    grid : array_like
        Output times, s (the first is the start).
    rtol, atol : float
        Integrator tolerances.
    lbnp : GProfile, optional
        Lower-body negative pressure, mmHg (default none).
    neck : GProfile, optional
        Neck-chamber pressure, mmHg gauge (default none).

    Returns
    -------
    casadi.Function
        ``casadi.integrator`` (x0, p[, z0]) -> (xf, zf) on ``grid``; differentiable
        (forward sensitivities) by CasADi.
    """
    u = input_expressions(dae, profile, suit, pbg, lbnp=lbnp, neck=neck)
    ode = ca.substitute(dae.ode, dae.u, u)
    problem = {"t": dae.t, "x": dae.x, "p": dae.p, "ode": ode}
    has_z = dae.z.numel() > 0
    if has_z:
        problem["z"] = dae.z
        problem["alg"] = ca.substitute(dae.alg, dae.u, u)
    opts = {
        "abstol": atol,
        "reltol": rtol,
        "max_num_steps": 200000,
        "scale_abstol": False,
    }
    solver = "idas" if has_z else "cvodes"
    if solver == "idas":
        opts["calc_ic"] = True
    else:
        opts["max_step_size"] = 0.01 if dae.fidelity == "pulsatile" else 0.0
        if opts["max_step_size"] == 0.0:
            del opts["max_step_size"]
    try:
        return ca.integrator("sim", solver, problem, float(grid[0]), grid, opts)
    except RuntimeError:
        opts.pop("scale_abstol", None)
        return ca.integrator("sim", solver, problem, float(grid[0]), grid, opts)


def warmup_integrator(dae, warm_s: float, rtol: float, atol: float) -> ca.Function:
    """The 1-G warm-up of a pulsatile run (no suit, no pressure breathing) as an integrator.

    Parameters
    ----------
    dae : CirculationDAE
        The pulsatile DAE.
    warm_s : float
        Warm-up duration, s (> 0).
    rtol, atol : float
        Integrator tolerances.

    Returns
    -------
    casadi.Function
        (x0, p) -> xf at [0, warm_s]: the state it ends on (last column) starts the run;
        differentiable by CasADi (the sensitivities of a pulsatile run go through it).
    """
    from .profiles import plateau

    return integrator(dae, plateau(1.0, warm_s + 1.0), "none", False, np.array([0.0, warm_s]), rtol, atol)


def _integrate(dae, profile, suit, pbg, grid, x0, z0, p_val, rtol, atol, lbnp=None, neck=None):
    F = integrator(dae, profile, suit, pbg, grid, rtol, atol, lbnp, neck)
    has_z = dae.z.numel() > 0
    args = {"x0": x0, "p": p_val}
    if has_z:
        args["z0"] = z0
    res = F(**args)
    X = np.array(res["xf"]).T
    Z = np.array(res["zf"]).T if has_z else np.zeros((len(grid), 0))
    return X, Z


class _CallableModule(type(sys.modules[__name__])):
    """``antig.simulate`` is both this module and the function: importing the submodule
    makes it the package's attribute ``simulate``, so the module calls the function."""

    def __call__(self, *args, **kwargs):
        return simulate(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
