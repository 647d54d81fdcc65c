"""The beat-averaged circulation DAE as a collocation stage model (controls: the suit
commands, exogenous: G and the mask pressure) and its transcription on a time grid
(docs/optimisation.md#transcription)."""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import units
from ..model import suit as suit_laws
from ..model.dae import CirculationDAE
from ..profiles import GProfile
from ..simulate import input_expressions
from .causal import causal_upper_bounds, crossing_times
from .collocation import collocate
from .nlp import Transcription
from .settings import OCPSettings
from .stage import DEGREE, U_SCALE_KPA, StageModel, mesh, radau_matrices

__all__ = ["circulation_stage", "build_time_transcription", "opening_g"]


class _SymbolicG:
    """Stands in for a GProfile inside :func:`antig.simulate.input_expressions`: G = a symbol."""

    def __init__(self, gz):
        self.gz = gz

    def __call__(self, t):
        return self.gz


def circulation_stage(dae: CirculationDAE, settings: OCPSettings, groups: list[list[str]],
                      g_as_decision: bool = False, g_control: bool = False, suit="none") -> StageModel:
    """The beat-averaged circulation DAE as a :class:`StageModel`.

    Controls: one suit command (kPa) per bladder group; exogenous: ``[gz, pbg]`` (G, mmHg),
    or ``[gz]`` with pressure breathing following its G law when G is a decision;
    parameters ``dae.p``; path signal ``dae.outputs[settings.signal]``.

    With ``g_control`` (the maneuver-limit problems, :mod:`antig.ocp.maneuver`) G is the
    LAST control instead (piecewise linear on the control grid like the commands; the
    controls are the groups' commands, then G) and there are no exogenous inputs; every
    input that depends on G (the given ``suit``'s law, e.g. the standard G-valve, and
    pressure breathing when ``settings.pressure_breathing``) follows it through
    :func:`antig.simulate.input_expressions`, the input law of ``antig simulate``; the
    bladders of ``groups`` (possibly none) take their command from the controls.

    Parameters
    ----------
    dae : CirculationDAE
        Beat-averaged; its inputs are ``gz``, ``pbg`` and ``suit_cmd_<bladder>``.
    settings : OCPSettings
        Read: ``signal`` and, with G a decision, ``pressure_breathing``.
    groups : list of list of str
        The bladders driven by each control (every bladder of the DAE in one group).
    g_as_decision : bool
        G is a decision (exogenous ``[gz]``) rather than a parameter (``[gz, pbg]``).
    g_control : bool
        G is the last control (see above); ``g_as_decision`` is then ignored.
    suit : {"none", "standard"} or SuitSchedule
        With ``g_control``: the law of the bladders outside ``groups`` (a function of t and
        G); ignored otherwise.

    Returns
    -------
    StageModel
        Scaled by ``dae.x_nominal`` and ``dae.z_nominal`` (algebraic residuals by 10); the
        volume states ``V_*`` bounded below by 1e-3 mL; control weights the groups'
        shares of the bladders (0 for a G control: it has no effort); ``z_guess`` the
        resting algebraic state (``dae.z_rest``).

    Raises
    ------
    ValueError
        If ``settings.signal`` is not an output of the DAE, or the DAE has an input other
        than ``gz``, ``pbg`` and the suit commands.
    """
    if settings.signal not in dae.outputs:
        raise ValueError(f"unknown constraint signal {settings.signal!r}")
    ng = len(groups)
    group_of = {b: i for i, grp in enumerate(groups) for b in grp}
    if g_control:
        other = [n for n in dae.u_names if n not in ("gz", "pbg", "lbnp", "neck") and not n.startswith("suit_cmd_")]
        if other:
            raise ValueError(f"input {other[0]!r} of the DAE has no role in the optimisation")
        c = ca.SX.sym("c", ng + 1)
        e = ca.SX.sym("e", 0)
        u = ca.vertsplit(input_expressions(dae, _SymbolicG(c[ng]), suit, settings.pressure_breathing))
        for b, i in group_of.items():
            u[dae.index("u", f"suit_cmd_{b}")] = units.convert(c[i], "kPa", "mmHg")
    else:
        c = ca.SX.sym("c", ng)
        e = ca.SX.sym("e", 1 if g_as_decision else 2)
        gz = e[0]
        if g_as_decision:
            pbg = suit_laws.pressure_breathing(dae.spec.suit, gz) if settings.pressure_breathing else ca.SX(0)
        else:
            pbg = e[1]
        u = []
        for name in dae.u_names:
            if name == "gz":
                u.append(gz)
            elif name == "pbg":
                u.append(pbg)
            elif name.startswith("suit_cmd_"):
                u.append(units.convert(c[group_of[name[len("suit_cmd_"):]]], "kPa", "mmHg"))
            elif name in ("lbnp", "neck"):
                u.append(ca.SX(0))  # no lower-body or neck chamber in a design problem
            else:
                raise ValueError(f"input {name!r} of the DAE has no role in the optimisation")
    fd = ca.Function("dae", [dae.t, dae.x, dae.z, dae.u, dae.p],
                     [dae.ode, dae.alg, dae.outputs[settings.signal]])
    ode, alg, sig = fd(dae.t, dae.x, dae.z, ca.vertcat(*u), dae.p)
    f = ca.Function("stage", [dae.t, dae.x, dae.z, c, e, dae.p], [ode, alg, sig])
    n_bl = sum(len(g) for g in groups)
    c_weights = np.array([len(g) / n_bl for g in groups])
    c_scale = None
    if g_control:  # G has no effort, and is not scaled (G ~ 1-10)
        c_weights = np.append(c_weights, 0.0)
        c_scale = np.append(np.full(ng, U_SCALE_KPA), 1.0)
    x_lb = np.array([1e-3 if n.startswith("V_") else -np.inf for n in dae.x_names])
    return StageModel(
        f=f, x_scale=np.asarray(dae.x_nominal, dtype=float),
        z_scale=np.asarray(dae.z_nominal, dtype=float) if dae.z.numel() else np.zeros(0),
        x_lb=x_lb,
        alg_scale=10.0, z_guess=None if dae.z_rest is None else np.asarray(dae.z_rest, dtype=float),
        c_weights=c_weights, c_scale=c_scale,
        x_names=list(dae.x_names), e_names=[] if g_control else (["gz"] if g_as_decision else ["gz", "pbg"]),
        p_names=list(dae.p_names),
    )


def build_time_transcription(dae: CirculationDAE, profile: GProfile, settings: OCPSettings,
                             t0: float, t_end: float, elastic: bool = False,
                             elastic_effort_weight: float = 1e-4, g_as_decision: bool = False,
                             g_bounds: tuple[float, float] = (-3.0, 12.0),
                             parallelization: str = "serial") -> Transcription:
    """The collocation NLP of a suit-schedule problem on a time grid.

    :func:`antig.ocp.design.build_transcription` picks this clock or the cardiac phase.

    Parameters
    ----------
    dae, profile, settings, t0, t_end, elastic, elastic_effort_weight, g_as_decision, g_bounds, parallelization
        As for :func:`antig.ocp.design.build_transcription`.

    Returns
    -------
    Transcription
        With ``dae``, ``profile``, ``settings`` and ``groups`` set.

    Raises
    ------
    ValueError
        If the model has no suit bladders or no resting state, or from
        :func:`circulation_stage`.
    """
    bladders = list(dae.spec.suit.bladders)
    if not bladders:
        raise ValueError(f"model {dae.spec.name} has no suit bladders to optimise")
    if dae.x_rest is None:
        raise ValueError("the DAE has no resting state")
    groups = [bladders] if settings.bladders == "shared" else [[b] for b in bladders]
    stage = circulation_stage(dae, settings, groups, g_as_decision)
    N = int(settings.intervals)
    # interval boundaries on the profile's knots (G corners: G is smooth inside every
    # interval) and on the start of the path constraint (it then holds from from_s exactly)
    brk = [float(t) for t in np.asarray(profile.knots[0], dtype=float)]
    if settings.from_s is not None:
        brk.append(float(settings.from_s))
    if settings.causal and g_as_decision:
        raise ValueError("causal commands need G known in advance of the solve: with G as a decision, "
                         "set causal = False in the settings")
    causal = settings.causal
    if causal:
        # and on the crossings of the valve's opening G: the causal bounds are exact there
        brk += crossing_times(profile, opening_g(settings, dae), t0, t_end)
    t_grid = mesh(t0, t_end, N, brk)
    tau = radau_matrices()[0]
    hk = np.diff(t_grid)
    t_col = np.array([t_grid[k] + tau[j] * hk[k] for k in range(N) for j in range(1, DEGREE + 1)])
    fu = ca.Function("u_fixed", [dae.t], [input_expressions(dae, profile, "none", settings.pressure_breathing)])
    U = np.array(fu.map(t_col.size)(t_col))
    E0 = U[[dae.index("u", "gz"), dae.index("u", "pbg")], :]
    active = settings.constraint.active(t_col, E0[0])
    tr = collocate(stage, t0, t_end, N, p_default=dae.p_values, x0_default=np.asarray(dae.x_rest),
                   e_default=None if g_as_decision else E0, c_max=settings.max_kPa,
                   rate_max_per_s=settings.rate_limit_kPa_per_s, objective=settings.objective,
                   smoothness=settings.smoothness, elastic=elastic, e_as_decision=g_as_decision,
                   e_bounds=g_bounds, threshold=settings.min_mmHg, active=active,
                   elastic_effort_weight=elastic_effort_weight, t_grid=t_grid,
                   shooting=settings.transcription == "multiple-shooting",
                   parallelization=parallelization)
    tr.dae, tr.profile, tr.settings, tr.groups = dae, profile, settings, groups
    tr.info["J_ref"] = tr.J_ref
    if causal:
        tr.ubx = causal_upper_bounds(tr, profile, opening_g(settings, dae), settings.ready_kPa)
    return tr


def opening_g(settings: OCPSettings, dae: CirculationDAE) -> float:
    """The opening G of the causal condition: the settings' or the model's standard valve's.

    Parameters
    ----------
    settings : OCPSettings
    dae : CirculationDAE

    Returns
    -------
    float
        G.
    """
    return settings.causal_opening_g(dae.spec.suit)
