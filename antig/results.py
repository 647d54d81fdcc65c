"""What every antig result offers people: a short ``repr``, a pandas table, and the
reading back of a saved output folder (:func:`load_result`; docs/outputs.md)."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SavedResult", "load_result", "to_dataframe", "short_repr"]

#: longest ``repr`` of a result (a notebook echo stays a few lines)
REPR_MAX_CHARS = 2000


def short_repr(title: str, lines: list[str]) -> str:
    """A result's ``repr``: a title line and a few indented lines of key numbers.

    Parameters
    ----------
    title : str
        The first line (the result's kind and what it is of).
    lines : list of str
        Key numbers with their units, one per line.

    Returns
    -------
    str
        At most :data:`REPR_MAX_CHARS` characters.
    """
    text = "\n".join([title] + [f"  {line}" for line in lines])
    return text if len(text) <= REPR_MAX_CHARS else text[: REPR_MAX_CHARS - 4] + " ..."


def to_dataframe(columns: list[tuple[str, np.ndarray]]):
    """A pandas DataFrame of named columns (units in the names, as in the CSV files).

    Parameters
    ----------
    columns : list of tuple of (str, numpy.ndarray)
        Column names and values of equal length.

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ImportError
        When pandas is not installed (``pip install "antig[dataframe]"``).
    """
    try:
        import pandas as pd
    except ImportError as exc:  # an optional extra
        raise ImportError('to_dataframe() needs pandas: pip install "antig[dataframe]"') from exc
    return pd.DataFrame({name: np.asarray(v) for name, v in columns})


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ValueError(f"{path}: empty file")
    head, body = rows[0], rows[1:]
    try:
        data = np.array([[float(v) for v in r] for r in body], dtype=float).reshape(len(body), len(head))
    except ValueError:
        raise ValueError(f"{path}: not a table of numbers under the header {', '.join(head)}") from None
    return {name: data[:, j] for j, name in enumerate(head)}


@dataclass
class SavedResult:
    """A result read back from an output folder of ``antig simulate`` or ``antig solve``.

    Attributes
    ----------
    folder : Path
        The output folder.
    kind : {"simulation", "optimization"}
        ``"optimization"`` when the folder holds a ``result.json``.
    trajectory : dict of str to numpy.ndarray
        The columns of ``trajectory.csv`` (units in the names: ``t_s``, ``gz``,
        ``p_eye_mmHg``, ``suit_abdomen_kPa``, ...).
    summary : dict
        ``summary.json``.
    record : dict or None
        ``result.json`` of an optimisation (status, effort, margins, baselines, solver).
    schedule : dict of str to numpy.ndarray or None
        The columns of ``schedule.csv`` of an optimisation.
    """

    folder: Path
    kind: str
    trajectory: dict[str, np.ndarray]
    summary: dict
    record: dict | None = None
    schedule: dict[str, np.ndarray] | None = field(default=None)

    @property
    def t(self) -> np.ndarray:
        """Time, s."""
        return self.trajectory["t_s"]

    def __getitem__(self, name: str) -> np.ndarray:
        """A trajectory column by its CSV name (``"p_eye_mmHg"``) or its output name (``"p_eye"``)."""
        if name in self.trajectory:
            return self.trajectory[name]
        # the column is the name plus its unit tag; "p_eye" -> p_eye_mmHg, not p_eye_sys_mmHg
        hits = sorted((c for c in self.trajectory if c.startswith(name + "_")), key=len)
        if hits:
            return self.trajectory[hits[0]]
        raise KeyError(f"no column {name!r} in {self.folder / 'trajectory.csv'}; columns: {', '.join(self.trajectory)}")

    def to_dataframe(self):
        """The trajectory as a pandas DataFrame (:func:`to_dataframe`).

        Returns
        -------
        pandas.DataFrame
        """
        return to_dataframe(list(self.trajectory.items()))

    def __repr__(self) -> str:
        lines = [f"{len(self.t)} samples, t = {self.t[0]:g} .. {self.t[-1]:g} s, {len(self.trajectory)} columns"]
        if "min_p_eye_mmHg" in self.summary:
            lines.append(f"min eye-level pressure {self.summary['min_p_eye_mmHg']:.1f} mmHg at "
                         f"{self.summary.get('t_min_p_eye_s', float('nan')):.2f} s")
        if self.record:
            r = self.record
            lines.append(f"status {r.get('status')}; effort {r.get('effort_kPa2_s', float('nan')):.1f} kPa^2 s; "
                         f"min margin {(r.get('constraint') or {}).get('min_margin_mmHg', float('nan')):.2f} mmHg")
        return short_repr(f"SavedResult({self.kind}, {str(self.folder)!r})", lines)


def load_result(folder) -> SavedResult:
    """Read an output folder written by ``antig simulate``, ``antig solve`` or ``.save()``.

    Parameters
    ----------
    folder : str or Path
        The folder holding ``trajectory.csv`` and ``summary.json`` (and, for an
        optimisation, ``result.json`` and ``schedule.csv``).

    Returns
    -------
    SavedResult

    Raises
    ------
    FileNotFoundError
        When the folder or its ``trajectory.csv`` / ``summary.json`` is missing.
    ValueError
        When a file is not what antig writes.
    """
    folder = Path(folder)
    for name in ("trajectory.csv", "summary.json"):
        if not (folder / name).is_file():
            raise FileNotFoundError(f"{folder}: no {name} (not an antig output folder)")
    traj = _read_csv(folder / "trajectory.csv")
    if "t_s" not in traj:
        raise ValueError(f"{folder / 'trajectory.csv'}: no t_s column")
    summary = json.loads((folder / "summary.json").read_text())
    record = schedule = None
    if (folder / "result.json").is_file():
        record = json.loads((folder / "result.json").read_text())
        if (folder / "schedule.csv").is_file():
            schedule = _read_csv(folder / "schedule.csv")
    return SavedResult(folder, "optimization" if record is not None else "simulation", traj, summary, record, schedule)
