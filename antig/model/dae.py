"""Assembly of a model specification into one CasADi DAE (SX, expanded).

:func:`build_dae` gives a semi-explicit DAE dx/dt = f(t, x, z, u, p), 0 = g(t, x, z, u, p)
in model units (mmHg, mL, s) with named states, algebraic variables, inputs (G, suit
commands, pressure breathing), parameters (the wall constants, the baroreflex set point
and any parameters named free) and outputs; blood is conserved by construction. The
variables, their names and units are listed in ``docs/model.md`` ("The assembled DAE").
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from .. import rheology, units
from ..smooth import smooth_diode, softplus, tanh_saturate
from . import compartments as comp_laws
from . import head as head_laws, heart, reflex, suit as suit_laws
from .spec import EFFECTORS, ModelSpec
from .steady import rest_state

__all__ = ["CirculationDAE", "build_dae", "assembled_dae", "FIDELITIES", "free_parameter_names", "myogenic_connections",
           "pulsatile_start", "VALVE_WIDTH_PARAM", "MYOGENIC_REF", "CARDIOPULMONARY", "EVERY", "rest_reference_outputs",
           "reference_parameter_name"]

FIDELITIES = ("beat-averaged", "pulsatile")

#: mmHg per (g/cm^3 * cm * G): rho g0 h / (dyn/cm^2 per mmHg)
_HYDRO = units.G0_CM_PER_S2 / units.MMHG_DYN_PER_CM2
#: width (mmHg) over which a venous or heart valve opens
VALVE_WIDTH_MMHG = 0.5
#: name of the venous valves' opening width among the model numbers (free parameter:
#: the optimiser's valve homotopy, antig.ocp.design, changes it without a rebuild)
VALVE_WIDTH_PARAM = "valves.width"


#: ``free`` of :func:`assemble` that makes every model number a symbol (the one symbolic
#: pass of a model: :func:`assembled_dae` substitutes the numbers that are not free)
EVERY = "every"
#: name of the autoregulation reference pressure of myogenic connection ``k`` (mmHg)
MYOGENIC_REF = "connections.{}.myogenic_ref"
#: key of the cardiopulmonary receptors' resting reference (:func:`rest_reference_outputs`)
CARDIOPULMONARY = "reflex.cardiopulmonary"
#: key of the resting pulse pressure the systolic-sensing paths compare with
PULSE = "reflex.pulse"


class _Params:
    """Model numbers that become CasADi parameters when they are free (or always)."""

    def __init__(self, free: tuple[str, ...] | str):
        self.every = free == EVERY
        self.free = set() if self.every else set(free)
        self.names: list[str] = []
        self.symbols: list[ca.SX] = []
        self.values: list[float] = []
        self.known: dict[str, float] = {}
        self.always: set[str] = set()

    def get(self, name: str, value: float, always: bool = False):
        self.known.setdefault(name, value)
        if always:
            self.always.add(name)
        if not (always or self.every or name in self.free):
            return value
        if name in self.names:
            return self.symbols[self.names.index(name)]
        sym = ca.SX.sym(name)
        self.names.append(name)
        self.symbols.append(sym)
        self.values.append(float(value))
        return sym


@dataclass
class CirculationDAE:
    """A circulation model as a CasADi DAE, with names, units and nominal values.

    Attributes
    ----------
    spec : ModelSpec
        The model it was built from.
    fidelity : str
        ``"beat-averaged"`` or ``"pulsatile"``.
    t, x, z, u, p : casadi.SX
        Time (s), differential states, algebraic variables, inputs, parameters.
    ode, alg : casadi.SX
        Right-hand side and algebraic residuals.
    x_names, z_names, u_names, p_names : list of str
        Names of the entries of ``x``, ``z``, ``u`` and ``p``.
    x_units, z_units, u_units : list of str
        Their units (``"mL"``, ``"mmHg"``, ``"mL/s"``, ``"1/min"``, ``"G"``, ...).
    p_values : numpy.ndarray
        Nominal parameter values (``reflex.p_set`` filled by the resting state).
    outputs : dict of str to casadi.SX
        Named outputs; units in ``output_units``.
    output_units : dict of str to str
        Unit of each output (``"mmHg"``, ``"mL"``, ``"mL/s"``, ``"L/min"``, ``"1/min"``,
        ``"G"``, ``"1"``).
    x_nominal, z_nominal : numpy.ndarray
        Typical magnitudes for scaling solvers.
    parameter_catalogue : dict of str to float
        Every model number that can be made free (:func:`free_parameter_names`) with its
        nominal value, in internal model units.
    x_rest, z_rest : numpy.ndarray or None
        The resting state (1 G, seated, no suit), set by :func:`build_dae`; for the
        pulsatile fidelity it starts in mid-diastole and ``z_rest`` is empty.
    rest_model : CirculationDAE or None
        The beat-averaged model without its resting references (each myogenic,
        head-autoregulation and reserve state relaxes to 1), with its resting state: the
        equations whose resting state gives the references. Set by :func:`build_dae`;
        :func:`antig.model.variants.variant_dae` solves it at new parameter values.
    """

    spec: ModelSpec
    fidelity: str
    t: ca.SX
    x: ca.SX
    z: ca.SX
    u: ca.SX
    p: ca.SX
    ode: ca.SX
    alg: ca.SX
    x_names: list[str]
    z_names: list[str]
    u_names: list[str]
    p_names: list[str]
    x_units: list[str]
    z_units: list[str]
    u_units: list[str]
    p_values: np.ndarray
    outputs: dict[str, ca.SX]
    output_units: dict[str, str]
    x_nominal: np.ndarray
    z_nominal: np.ndarray
    parameter_catalogue: dict[str, float] = field(default_factory=dict)
    x_rest: np.ndarray | None = None
    z_rest: np.ndarray | None = None
    rest_model: "CirculationDAE | None" = field(default=None, repr=False, compare=False)

    # -- convenience -------------------------------------------------------------
    def index(self, kind: str, name: str) -> int:
        """Position of ``name`` among the ``kind`` ("x", "z", "u", "p") variables.

        Parameters
        ----------
        kind : {"x", "z", "u", "p"}
            Differential states, algebraic variables, inputs or parameters.
        name : str
            Variable name, e.g. ``"V_art_thorax"``, ``"gz"``, ``"walls.arteries.A"``.

        Returns
        -------
        int
            Its index in ``x``, ``z``, ``u`` or ``p``.

        Raises
        ------
        KeyError
            If there is no such variable (the message lists the known names).
        """
        names = getattr(self, f"{kind}_names")
        try:
            return names.index(name)
        except ValueError:
            raise KeyError(f"no {kind} variable {name!r}; known: {', '.join(names)}") from None

    def function(self, name: str = "dae") -> ca.Function:
        """f(t, x, z, u, p) -> (ode, alg) as an expanded SX Function.

        Parameters
        ----------
        name : str, optional
            Name of the CasADi Function (default ``"dae"``).

        Returns
        -------
        casadi.Function
            Inputs ``t`` (s), ``x``, ``z``, ``u``, ``p``; outputs ``ode`` (d/dt of the states,
            their unit per s) and ``alg`` (algebraic residuals, mmHg).
        """
        return ca.Function(
            name, [self.t, self.x, self.z, self.u, self.p], [self.ode, self.alg],
            ["t", "x", "z", "u", "p"], ["ode", "alg"],
        )

    def output_function(self, names: list[str] | None = None) -> ca.Function:
        """y(t, x, z, u, p) for the named outputs (all by default), stacked.

        Parameters
        ----------
        names : list of str, optional
            Output names (keys of ``outputs``), in the order wanted; default all, in the order
            of ``outputs``.

        Returns
        -------
        casadi.Function
            Inputs ``t``, ``x``, ``z``, ``u``, ``p``; one output ``y``, a column of
            ``len(names)`` values in the units of ``output_units``.

        Raises
        ------
        KeyError
            For a name that is not an output.
        """
        names = list(self.outputs) if names is None else names
        y = ca.vertcat(*[self.outputs[n] for n in names])
        return ca.Function("outputs", [self.t, self.x, self.z, self.u, self.p], [y],
                           ["t", "x", "z", "u", "p"], ["y"])

    def with_parameters(self, **values: float) -> "CirculationDAE":
        """A copy with some nominal parameter values replaced (by name).

        Parameters
        ----------
        **values : float
            Parameter name -> new nominal value in internal model units. Names that are not
            Python identifiers (``"walls.arteries.A"``) are passed with ``**{...}``.

        Returns
        -------
        CirculationDAE
            A shallow copy sharing the symbols and expressions, with new ``p_values``.

        Raises
        ------
        KeyError
            For a name that is not a parameter of the DAE.
        """
        pv = self.p_values.copy()
        for k, v in values.items():
            pv[self.index("p", k)] = v
        return replace(self, p_values=pv)

    def u_rest(self) -> np.ndarray:
        """Inputs at rest: 1 G, suit and pressure breathing off.

        Returns
        -------
        numpy.ndarray
            Shape ``(len(u_names),)``: ``gz`` = 1 G, bladder commands, ``pbg``,
            ``lbnp`` and ``neck`` 0 mmHg.
        """
        u = np.zeros(len(self.u_names))
        u[self.index("u", "gz")] = 1.0
        return u


def myogenic_connections(spec: ModelSpec) -> list[str]:
    """The connections with local autoregulation (a positive ``myogenic_gain``), in file order.

    Parameters
    ----------
    spec : ModelSpec
        The model.

    Returns
    -------
    list of str
        Connection names; each has the reference pressure :data:`MYOGENIC_REF`.
    """
    return [k for k, c in spec.connections.items() if c.myogenic_gain > 0]


def rest_reference_outputs(spec: ModelSpec) -> dict[str, str]:
    """The model's references taken from its resting state: key -> the output that gives it.

    Local autoregulation compares each myogenic connection's upstream transmural pressure
    with its resting value (key: the connection's name); the head's autoregulation and
    oxygen reserves compare retinal perfusion pressure and cerebral flow with theirs
    (keys ``head.retina`` and ``head.brain``).

    Parameters
    ----------
    spec : ModelSpec

    Returns
    -------
    dict of str to str
        In a fixed order: the myogenic connections in file order, then the head's, then
        the cardiopulmonary receptors' resting transmural pressure (key
        :data:`CARDIOPULMONARY`) and the resting pulse pressure (key :data:`PULSE`) when
        the reflex uses them.
    """
    refs = {k: f"ptm_{spec.connections[k].source}" for k in myogenic_connections(spec)}
    if spec.head is not None:
        refs["head.retina"] = "retinal_perfusion_pressure"
        refs["head.brain"] = "q_cerebral"
    if spec.reflex.cardiopulmonary_compartment is not None:
        refs[CARDIOPULMONARY] = f"ptm_{spec.reflex.cardiopulmonary_compartment}"
    if any(e.pulse_weight != 0 for e in spec.reflex.effectors.values()):
        refs[PULSE] = "pulse_pressure"
    return refs


def reference_parameter_name(key: str) -> str:
    """Name of a resting reference as a DAE parameter (:mod:`antig.sensitivity.model`).

    Parameters
    ----------
    key : str
        A key of :func:`rest_reference_outputs`.

    Returns
    -------
    str
        ``connections.<k>.myogenic_ref`` (:data:`MYOGENIC_REF`), ``head.<tissue>.rest_perfusion``
        ``reflex.cardiopulmonary_ref`` or ``reflex.pulse_ref``.
    """
    if key in (CARDIOPULMONARY, PULSE):
        return f"{key}_ref"
    return f"{key}.rest_perfusion" if key.startswith("head.") else MYOGENIC_REF.format(key)


#: the states that relax to 1 in the pass without references (whose resting state gives them)
_REFERENCE_STATES = {"head.retina": ("autoregulation_retina", "vision_reserve"),
                     "head.brain": ("autoregulation_brain", "brain_reserve"),
                     "reflex.cardiopulmonary": (), "reflex.pulse": ()}


def _reference_states(key: str) -> tuple[str, ...]:
    return _REFERENCE_STATES.get(key, (f"myogenic_{key}",))


def _rest_references(spec, dae, x, z) -> dict[str, float]:
    """The values of :func:`rest_reference_outputs` at the resting state (x, z)."""
    refs = rest_reference_outputs(spec)
    if not refs:
        return {}
    y = np.array(dae.output_function(list(refs.values()))(0.0, x, z, dae.u_rest(), dae.p_values)).ravel()
    return {k: float(v) for k, v in zip(refs, y)}


@dataclass(frozen=True)
class _Build:
    """The one symbolic pass of a model at one fidelity: every model number and every
    autoregulation reference a symbol (the DAE holds no ``spec``: the cache must not keep
    the model alive)."""

    dae: CirculationDAE
    names: tuple
    symbols: tuple
    values: tuple
    always: frozenset
    refs: dict
    catalogue: dict


#: (id(spec), fidelity) -> (a weak reference to the spec, its _Build); an entry goes when
#: its spec does (weakref.finalize)
_BUILDS: dict[tuple, tuple] = {}


def _build(spec: ModelSpec, fidelity: str) -> _Build:
    """The symbolic pass of ``spec`` at ``fidelity``, made once per model and cached."""
    key = (id(spec), fidelity)
    hit = _BUILDS.get(key)
    if hit is not None and hit[0]() is spec:
        return hit[1]
    refs = {k: ca.SX.sym(reference_parameter_name(k)) for k in rest_reference_outputs(spec)}
    dae, P = assemble(spec, fidelity, EVERY, myogenic_ref=refs)
    b = _Build(dae=replace(dae, spec=None), names=tuple(P.names), symbols=tuple(P.symbols),
               values=tuple(P.values), always=frozenset(P.always), refs=refs, catalogue=dict(P.known))
    weakref.finalize(spec, _BUILDS.pop, key, None).atexit = False
    _BUILDS[key] = (weakref.ref(spec), b)
    return b


def free_parameter_names(spec: ModelSpec) -> list[str]:
    """Every model number that can be made a free parameter of the DAE, by name.

    Read from the catalogue of the model's one symbolic pass (beat-averaged; made once per
    model and shared with :func:`build_dae` and :func:`assembled_dae`).

    Parameters
    ----------
    spec : ModelSpec
        A validated model.

    Returns
    -------
    list of str
        Sorted names such as ``"walls.arteries.A"``, ``"connections.<name>.resistance"``,
        ``"levels.eye"``, valid for the ``free`` argument of :func:`build_dae`.
    """
    return sorted(_build(spec, "beat-averaged").catalogue)


def assembled_dae(spec: ModelSpec, fidelity: str = "beat-averaged", free: tuple[str, ...] = (),
                  myogenic_ref: dict | None = None, ref_parameters: bool = False) -> CirculationDAE:
    """The DAE of ``spec`` with ``free`` as parameters, from the model's one symbolic pass.

    The pass (:func:`assemble` with every model number a symbol, made once per model and
    fidelity) is specialised by substituting the numbers that are not free (nor always
    parameters: the wall constants, ``reflex.p_set``) and the autoregulation references.
    No resting state is computed (:func:`build_dae` does).

    Parameters
    ----------
    spec : ModelSpec
        The model.
    fidelity : {"beat-averaged", "pulsatile"}
        The heart model.
    free : tuple of str
        Model numbers to keep as parameters (as :func:`build_dae`'s ``free``); names this
        fidelity does not use are ignored.
    myogenic_ref : dict or None
        The resting references (:func:`rest_reference_outputs`): the reference pressure
        (mmHg) of every myogenic connection and the head's resting retinal perfusion
        pressure (mmHg) and cerebral flow (mL/s); None: no autoregulation, each myogenic,
        head-autoregulation and reserve state relaxes to 1 (the equations whose resting
        state gives the references).
    ref_parameters : bool
        Keep the references as parameters (:func:`reference_parameter_name`), after the
        others in ``p``, with ``myogenic_ref`` as their values (:mod:`antig.sensitivity.model`
        differentiates through them).

    Returns
    -------
    CirculationDAE
        With ``spec`` set and no resting state yet.
    """
    b = _build(spec, fidelity)
    free = set(free)
    keep = [i for i, n in enumerate(b.names) if n in free or n in b.always]
    drop = sorted(set(range(len(b.names))) - set(keep))
    dae = b.dae
    ode = dae.ode
    if myogenic_ref is None:
        rows = [ode[k] for k in range(ode.numel())]
        for k in b.refs:
            for n in _reference_states(k):
                i = dae.index("x", n)
                rows[i] = 1.0 - dae.x[i]
        ode = ca.vertcat(*rows)
        ref_values = {k: 1.0 for k in b.refs}  # no longer in the equations
        for key in (CARDIOPULMONARY, PULSE):
            if key in b.refs:
                # no states of its own: the reference is the sensed quantity itself, so
                # the reflex input is zero in this pass
                ref_values[key] = dae.outputs[rest_reference_outputs(spec)[key]]
    else:
        ref_values = {k: float(myogenic_ref[k]) for k in b.refs}
    refs = [] if ref_parameters else list(b.refs)
    exprs = [ode, dae.alg, *dae.outputs.values()]
    # references that are expressions first (they hold model numbers substituted next)
    by_expr = [k for k in refs if isinstance(ref_values[k], ca.SX)]
    if by_expr:
        exprs = ca.substitute(exprs, [b.refs[k] for k in by_expr], [ref_values[k] for k in by_expr])
    refs = [k for k in refs if k not in by_expr]
    old = [b.symbols[i] for i in drop] + [b.refs[k] for k in refs]
    new = [b.values[i] for i in drop] + [ref_values[k] for k in refs]
    if old:
        exprs = ca.substitute(exprs, old, [ca.SX(v) for v in new])
    p = [b.symbols[i] for i in keep]
    p_names = [b.names[i] for i in keep]
    p_values = [b.values[i] for i in keep]
    if ref_parameters:
        p += [b.refs[k] for k in b.refs]
        p_names += [reference_parameter_name(k) for k in b.refs]
        p_values += [ref_values[k] for k in b.refs]
    return replace(
        dae, spec=spec, ode=exprs[0], alg=exprs[1], outputs=dict(zip(dae.outputs, exprs[2:])),
        p=ca.vertcat(*p), p_names=p_names, p_values=np.array(p_values, dtype=float),
        parameter_catalogue=dict(b.catalogue),
    )


def build_dae(spec: ModelSpec, fidelity: str = "beat-averaged", free: tuple[str, ...] = (),
              rest_guess=None) -> CirculationDAE:
    """Assemble the circulation of ``spec`` into a CasADi DAE and find its resting state.

    One symbolic pass of the model (per fidelity, shared with :func:`free_parameter_names`
    and :func:`assembled_dae`): the resting state is found without local autoregulation
    (the rest model: each myogenic, head-autoregulation and reserve state relaxes to 1),
    which gives the reference pressures (the resting transmural pressures, so the full
    model rests in the same state).
    The references are parameters of the DAE (:func:`reference_parameter_name`, after the
    others), so that a new parameter value recomputes them without a rebuild
    (:func:`antig.model.variants.variant_dae`: what a parameter change means).

    Parameters
    ----------
    spec : ModelSpec
        A validated model (:func:`antig.model.load_model`).
    fidelity : {"beat-averaged", "pulsatile"}
        Beat-averaged (Frank-Starling filling, no beats: fast design) or pulsatile (the
        seed's thick-walled spherical ventricle with a time-varying activation, valves).
    free : tuple of str
        Further model numbers to expose as parameters (see :func:`free_parameter_names`);
        the wall constants are always parameters.
    rest_guess : tuple of (x0, z0, p_set), optional
        A starting point for the resting-state Newton solve (:func:`antig.model.steady.rest_state`),
        e.g. the resting state of a nearby model (the calibration's iterations).

    Returns
    -------
    CirculationDAE
        With ``reflex.p_set`` set to the resting (1 G, seated, no suit) baroreceptor
        pressure of the beat-averaged model, the resting references as parameters and
        ``rest_model`` set.

    Raises
    ------
    ValueError
        For an unknown fidelity.
    KeyError
        For an unknown name in ``free`` (the message lists the valid names).
    SteadyStateError
        If the resting state cannot be found.
    """
    if fidelity not in FIDELITIES:
        raise ValueError(f"unknown fidelity {fidelity!r}; choose one of {', '.join(FIDELITIES)}")
    free = tuple(free)
    valid = set(_build(spec, "beat-averaged").catalogue) | set(_build(spec, fidelity).catalogue)
    unknown = sorted(set(free) - valid)
    if unknown:
        raise KeyError(
            f"unknown free parameter(s) {', '.join(unknown)}; valid names: {', '.join(sorted(valid))}"
        )
    base0 = assembled_dae(spec, "beat-averaged", free, myogenic_ref=None)
    x_a, z_a, p_set_a = rest_state(base0, guess=rest_guess)
    rest_model = base0.with_parameters(**{"reflex.p_set": p_set_a})
    rest_model.x_rest, rest_model.z_rest = x_a, z_a
    refs = _rest_references(spec, rest_model, x_a, z_a)
    # the references are parameters of the graph: a new pilot (antig.model.variants)
    # recomputes them without a rebuild
    base = assembled_dae(spec, "beat-averaged", free, myogenic_ref=refs, ref_parameters=True)
    dae = base if fidelity == "beat-averaged" else assembled_dae(spec, fidelity, free, myogenic_ref=refs,
                                                                 ref_parameters=True)
    # the resting state IS the rest model's (with the references at their resting values
    # the full model rests there too: every myogenic, autoregulation and reserve state at 1)
    x0, z0, p_set = x_a, z_a, p_set_a
    i_set = dae.index("p", "reflex.p_set")
    dae.p_values[i_set] = p_set
    dae.rest_model = rest_model
    if fidelity == "beat-averaged":
        dae.x_rest, dae.z_rest = x0, z0
    else:
        dae.x_rest, dae.z_rest = pulsatile_start(spec, dae, base, x0, z0), np.zeros(0)
    return dae


def pulsatile_start(spec: ModelSpec, dae: CirculationDAE, base: CirculationDAE, x0, z0) -> np.ndarray:
    """The pulsatile model's initial state from the beat-averaged resting state.

    It starts in mid-diastole with the ventricle full: the beat-averaged model holds the
    mean ventricular volume (V_ed + V_es) / 2, so the compartment filling the left heart
    gives up the difference to keep the blood volume. The map is affine in (x0, z0)
    (post-optimal and simulation sensitivities differentiate it by differences).

    Parameters
    ----------
    spec : ModelSpec
        The model.
    dae : CirculationDAE
        The pulsatile DAE (its state names).
    base : CirculationDAE
        The beat-averaged DAE that (x0, z0) belong to.
    x0, z0 : array_like
        Beat-averaged resting state (mL, ...) and its algebraic part (V_ed, V_es, mL).

    Returns
    -------
    numpy.ndarray
        The pulsatile initial state, shape ``(len(dae.x_names),)``, model units.
    """
    x0, z0 = np.asarray(x0, dtype=float), np.asarray(z0, dtype=float)
    V_ed, V_es = z0[base.index("z", "V_ed")], z0[base.index("z", "V_es")]
    xr = np.zeros(len(dae.x_names))
    for k, n in enumerate(dae.x_names):
        if n in base.x_names:
            xr[k] = x0[base.index("x", n)]
    xr[dae.index("x", "V_lv")] = V_ed
    xr[dae.index("x", "phase")] = 0.5
    xr[dae.index("x", f"V_{spec.left_heart.source}")] -= (V_ed - V_es) / 2
    return xr


def assemble(spec: ModelSpec, fidelity: str, free: tuple[str, ...], myogenic_ref: dict | None):
    """The DAE of a model with its autoregulation references given (one symbolic pass).

    :func:`build_dae`, :func:`assembled_dae` and :func:`free_parameter_names` call it once
    per model and fidelity, with every model number free (:data:`EVERY`) and symbols as
    the references, and substitute numbers for what is not free.

    Parameters
    ----------
    spec : ModelSpec
        The model.
    fidelity : {"beat-averaged", "pulsatile"}
        The heart model.
    free : tuple of str or EVERY
        Model numbers to make DAE parameters (as :func:`build_dae`'s ``free``), or every one.
    myogenic_ref : dict or None
        The resting references of :func:`rest_reference_outputs` (numbers or CasADi
        symbols): the autoregulation pressure of each myogenic connection (mmHg) and the
        resting retinal perfusion pressure (mmHg) and cerebral flow (mL/s); None: no
        autoregulation, and the reserves held at 1 (the pass that finds the resting state).

    Returns
    -------
    dae : CirculationDAE
        The DAE (no resting state yet).
    params : object
        The parameter table of the build (its ``known`` names).
    """
    P = _Params(free)
    t = ca.SX.sym("t")
    xs: list[tuple[str, ca.SX, str, float]] = []  # name, symbol, unit, nominal
    rhs: dict[str, Any] = {}

    def state(name, unit, nominal):
        s = ca.SX.sym(name)
        xs.append((name, s, unit, nominal))
        rhs[name] = 0
        return s

    u_names = ["gz"] + [f"suit_cmd_{b}" for b in spec.suit.bladders] + ["pbg", "lbnp", "neck"]
    u_units = ["G"] + ["mmHg"] * len(spec.suit.bladders) + ["mmHg", "mmHg", "mmHg"]
    u_syms = {n: ca.SX.sym(n) for n in u_names}
    gz = u_syms["gz"]

    # --- hydrostatics ---------------------------------------------------------------
    rho = P.get("blood.density", spec.blood_density)
    cos_seat = ca.cos(P.get("posture.seat_back_angle", spec.seat_back_angle))

    def hydro(dh):
        """Pressure gain (mmHg) going down by ``dh`` cm of body axis at the current G."""
        return rho * _HYDRO * gz * cos_seat * dh

    # --- state variables ------------------------------------------------------------
    comps = spec.compartments
    V = {c: state(f"V_{c}", "mL", 500.0) for c in comps}
    eff = {}
    chain = {}
    n_baro = spec.reflex.delay_stages
    for e in EFFECTORS:
        chain[e] = [state(f"baro_{e}_{k + 1}", "mmHg", 90.0) for k in range(n_baro)]
        eff[e] = state(e, "1/min" if e == "hr" else "1", spec.reflex.effectors[e].rest)
    hr_eff = spec.reflex.effectors["hr"]
    if hr_eff.vagal_fraction > 0:
        # fast vagal heart-rate path: its own short delay chain and a deviation from rest
        chain["hr_vagal"] = [state(f"baro_hr_vagal_{k + 1}", "mmHg", 90.0) for k in range(n_baro)]
        hr_vagal = state("hr_vagal", "1/min", 10.0)
    bladder = {}
    suit_chain = {}
    for b in spec.suit.bladders:
        n_s = spec.suit.delay_stages if spec.suit.delay > 0 else 0
        suit_chain[b] = [state(f"suit_{b}_delay_{k + 1}", "mmHg", 100.0) for k in range(n_s)]
        bladder[b] = state(f"suit_{b}", "mmHg", 100.0)
    Q_inert = {k: state(f"Q_{k}", "mL/s", 50.0) for k, c in spec.connections.items() if c.inertance}
    myo = {k: state(f"myogenic_{k}", "1", 1.0) for k, c in spec.connections.items() if c.myogenic_gain > 0}
    reserve, autoreg = {}, {}

    def head_ref(key):
        """A head reference (without references, 1: the outputs that use it are then only
        placeholders, as in :func:`assembled_dae`)."""
        return 1.0 if myogenic_ref is None else myogenic_ref[key]

    if spec.head is not None:
        reserve = {n: state(n, "1", 1.0) for n in ("vision_reserve", "brain_reserve")}
        autoreg = {t: state(f"autoregulation_{t}", "1", 1.0) for t in ("retina", "brain")}
    if fidelity == "pulsatile":
        V_lv = state("V_lv", "mL", 100.0)
        phase = state("phase", "beat", 10.0)

    # heart rate: the slow (sympathetic) path state plus the fast vagal deviation
    hr = eff["hr"] + hr_vagal if hr_eff.vagal_fraction > 0 else eff["hr"]
    contractility = eff["contractility"]
    f_res = eff["resistance"]
    tone = eff["venous_tone"]

    # --- external and compartment pressures -----------------------------------------
    p_ith = P.get("thorax.intrathoracic_pressure", spec.intrathoracic_pressure) + P.get(
        "suit.pressure_breathing.transmission", spec.suit.pbg_transmission
    ) * u_syms["pbg"]
    if "abdomen" in bladder and spec.suit.bladders["abdomen"].thoracic_transmission > 0:
        # the abdominal bladder pushes the viscera and the diaphragm up
        p_ith = p_ith + P.get(
            "suit.bladders.abdomen.thoracic_transmission", spec.suit.bladders["abdomen"].thoracic_transmission
        ) * bladder["abdomen"]
    wallA = {g: P.get(f"walls.{g}.A", w.A, always=True) for g, w in spec.walls.items()}
    wallB = {g: P.get(f"walls.{g}.B", w.B, always=True) for g, w in spec.walls.items()}
    p_ext, p_tm, p = {}, {}, {}
    height = {n: P.get(f"compartments.{n}.height", c.height) for n, c in comps.items()}
    if spec.legs_straight_heights:
        # posture: 0 seated (the compartments' heights), 1 with the legs in line with the
        # trunk (their [posture.legs_straight] heights), for supine, tilt and standing
        straight = P.get("posture.legs_straight", 0.0)
        for n, h in spec.legs_straight_heights.items():
            height[n] = height[n] + straight * (P.get(f"posture.legs_straight.{n}", h) - height[n])
    lv_h = {k: P.get(f"levels.{k}", v) for k, v in spec.levels.items()}
    hd = spec.head

    def p_at(name, h):
        """Pressure (mmHg) inside compartment ``name`` referred to height ``h``."""
        return p[name] + hydro(height[name] - h)

    def icp_at(h):
        """Intracranial pressure (mmHg) at height ``h``: the CSF column from brain level."""
        return icp + head_laws.CSF_DENSITY / rho * hydro(lv_h["brain"] - h)

    # the intracranial compartments' surroundings need the intracranial pressure, which
    # needs the cerebral venous pressure: they come last
    order = [n for n, c in comps.items() if c.region != "intracranial"]
    order += [n for n, c in comps.items() if c.region == "intracranial"]
    def intracranial_pressure():
        """At brain level: the cerebral venous pressure there (below the collapsed jugular
        veins it falls with G, the cranial siphon) plus the CSF's outflow gradient."""
        return P.get("head.csf_venous_gradient", hd.csf_venous_gradient) + p_at(hd.venous_compartment, lv_h["brain"])

    icp = None
    for name in order:
        c = comps[name]
        if c.region == "intracranial" and icp is None:
            icp = intracranial_pressure()
        if c.region == "thorax":
            ext = p_ith
        elif c.region == "lungs":
            # alveolar vessels see the alveolar (mask) pressure, 0 at rest; the others
            # (extra-alveolar vessels, pulmonary veins, left atrium) follow pleural
            # pressure, referred to rest (the resting pulmonary volume is calibrated)
            w_alv = P.get("thorax.pulmonary_alveolar_fraction", spec.pulmonary_alveolar_fraction)
            ext = w_alv * u_syms["pbg"] + (1 - w_alv) * (p_ith - spec.intrathoracic_pressure)
        elif c.region == "none":
            ext = 0.0
        elif c.region == "intracranial":
            ext = icp_at(height[name])
        else:
            tissue = P.get(f"tissue_pressure_per_g.{c.region}", spec.tissue_pressure_per_g[c.region])
            ext = tissue * (gz - 1)
            if c.region == "abdomen" and spec.abdominal_transmission > 0:
                # the diaphragm passes a rise of pleural pressure on to the abdomen
                ext = ext + P.get("thorax.abdominal_transmission", spec.abdominal_transmission) * (
                    p_ith - spec.intrathoracic_pressure)
            if c.region in bladder:
                cov = P.get(f"suit.bladders.{c.region}.coverage", spec.suit.bladders[c.region].coverage)
                tr = P.get(f"compartments.{name}.suit_transmission", c.suit_transmission)
                ext = ext + tr * cov * bladder[c.region]
            if c.region in spec.lbnp_transmission:
                # a lower-body negative-pressure chamber around this region (input lbnp, <= 0)
                ext = ext + P.get(f"lbnp.{c.region}", spec.lbnp_transmission[c.region]) * u_syms["lbnp"]
        A_c = wallA[c.wall] if c.wall else None
        B_c = wallB[c.wall] if c.wall else None
        tm = comp_laws.transmural_pressure(c, V[name], A_c, B_c, tone if c.venous_tone else 1.0)
        p_ext[name], p_tm[name], p[name] = ext, tm, ext + tm
    if hd is not None and icp is None:
        icp = intracranial_pressure()

    # --- heart ----------------------------------------------------------------------
    rh, lh = spec.right_heart, spec.left_heart
    p_fill_r = p_at(rh.source, 0.0) - p_ith
    sv_r = heart.right_stroke_volume(
        p_fill_r, contractility,
        P.get("heart.right.gain", rh.gain), P.get("heart.right.sv_max", rh.sv_max),
        P.get("heart.right.p0", rh.p0),
    )
    q_right = hr / 60 * sv_r
    rhs[f"V_{rh.source}"] -= q_right
    rhs[f"V_{rh.target}"] += q_right

    lv_wall = spec.walls[lh.wall]
    A_lv, B_lv = wallA[lh.wall], wallB[lh.wall]
    B_sys = P.get(f"walls.{lh.wall}.B_systole", lv_wall.B_systole, always=True)
    r1_lv = P.get("heart.left.radius", lh.radius)
    r2_lv = r1_lv + P.get("heart.left.thickness", lh.thickness)
    p_fill_l = p_at(lh.source, 0.0) - p_ith
    p_eject_l = p_at(lh.target, 0.0) - p_ith
    zs: list[tuple[str, ca.SX, str, float]] = []
    alg = []
    if fidelity == "beat-averaged":
        V_ed = ca.SX.sym("V_ed")
        V_es = ca.SX.sym("V_es")
        zs += [("V_ed", V_ed, "mL", 120.0), ("V_es", V_es, "mL", 50.0)]
        alg += [
            heart.lv_pressure(V_ed, r1_lv, r2_lv, A_lv, B_lv) - p_fill_l,
            heart.lv_pressure(V_es, r1_lv, r2_lv, A_lv, contractility * B_sys) - p_eject_l,
        ]
        sv_l = softplus(V_ed - V_es, 1.0)
        q_left = hr / 60 * sv_l
        # pulse pressure of the arterial windkessel: SV over the effective compliance that
        # the ejected volume distends (calibrated once against the pulsatile fidelity);
        # mean pressure sits one third of the pulse above diastole
        pulse = sv_l / P.get("heart.left.pulse_compliance", lh.pulse_compliance)
        q_mitral = q_aortic = q_left
        lv_volume = (V_ed + V_es) / 2
        p_lv = None
    else:
        m = heart.activation_exponent(lh.systole_fraction)
        act = heart.activation(phase, m)
        B_t = B_lv + (contractility * B_sys - B_lv) * act
        p_lv = p_ith + heart.lv_pressure(V_lv, r1_lv, r2_lv, A_lv, B_t)
        q_mitral = smooth_diode(p_at(lh.source, 0.0) - p_lv, P.get("heart.left.mitral_resistance", lh.mitral_resistance), VALVE_WIDTH_MMHG)
        q_aortic = smooth_diode(p_lv - p_at(lh.target, 0.0), P.get("heart.left.aortic_resistance", lh.aortic_resistance), VALVE_WIDTH_MMHG)
        rhs["V_lv"] = q_mitral - q_aortic
        rhs["phase"] = hr / 60
        q_left = q_aortic
        lv_volume = V_lv
        # stroke volume of the current beat is only known over a cycle; report the
        # beat-averaged estimate from the flow
        sv_l = q_aortic * 60 / hr
        pulse = 0.0  # pressures are instantaneous: systole and diastole are their extremes
    rhs[f"V_{lh.source}"] -= q_mitral
    rhs[f"V_{lh.target}"] += q_aortic

    # --- levels -------------------------------------------------------------------------
    p_heart = p_at(spec.arch_compartment, 0.0)
    p_arch = p_at(spec.arch_compartment, lv_h["arch"])
    p_carotid = p_at(spec.head_compartment, lv_h["carotid"])
    p_eye = p_at(spec.head_compartment, lv_h["eye"])
    p_brain = p_at(spec.head_compartment, lv_h["brain"])

    # --- connections ------------------------------------------------------------------
    flows = {}
    tau_y = P.get("blood.casson_yield_stress", spec.casson_yield_stress)
    mu_c = P.get("blood.casson_viscosity", spec.casson_viscosity)
    for k, c in spec.connections.items():
        R = P.get(f"connections.{k}.resistance", c.resistance)
        if c.reflex_resistance:
            R = R * f_res
        f_myo = 1.0
        if k in myo:
            # local autoregulation: resistance follows the upstream transmural pressure
            # relative to rest, (p_tm / p_tm,rest)^gain, with a first-order lag
            f_myo = myo[k]
            R = R * f_myo
            if myogenic_ref is None:
                rhs[f"myogenic_{k}"] = 1.0 - f_myo
            else:
                ratio = ca.fmax(p_tm[c.source], 1.0) / myogenic_ref[k]
                gain = P.get(f"connections.{k}.myogenic_gain", c.myogenic_gain)
                # smooth saturation at the bed's largest constriction and its largest
                # dilation (each side its own limit)
                f_max = P.get(f"connections.{k}.myogenic_max", c.myogenic_max)
                f_min = P.get(f"connections.{k}.myogenic_min", c.myogenic_min)
                target = tanh_saturate(ratio**gain, f_min, f_max)
                rhs[f"myogenic_{k}"] = (target - f_myo) / c.myogenic_time_constant
        if c.waterfall is None:
            dp = p_at(c.source, height[c.target]) - p[c.target]
        else:
            # a segment that collapses where its pressure falls below the surroundings'
            h_w = P.get(f"connections.{k}.waterfall_height", c.waterfall_height)
            p_s = 0.0 if c.waterfall == "atmosphere" else icp_at(h_w)
            pulse_up = pulse if comps[c.source].kind == "artery" else 0.0
            dp = head_laws.waterfall_drive(p_at(c.source, h_w), pulse_up, p_at(c.target, h_w), p_s)
        if c.inertance:
            Qk = Q_inert[k]
            rhs[f"Q_{k}"] = (dp - R * Qk) / c.inertance
        elif c.law == "linear":
            Qk = dp / R
        elif c.law == "valve":
            Qk = smooth_diode(dp, R, P.get(VALVE_WIDTH_PARAM, VALVE_WIDTH_MMHG))
        else:  # casson: equivalent bundle of narrow vessels with Poiseuille resistance R
            R0 = c.resistance  # vessel count from the nominal (unconstricted) resistance
            r_cap, L_cap = c.casson_radius, c.casson_length
            n_cap = 8 * spec.casson_viscosity * L_cap / (math.pi * r_cap**4 * R0 * units.MMHG_DYN_PER_CM2)
            grad = dp * units.MMHG_DYN_PER_CM2 / L_cap
            Qk = n_cap * rheology.casson_flow_smooth(grad, r_cap, tau_y, mu_c)
            if c.reflex_resistance:
                Qk = Qk / f_res
            Qk = Qk / f_myo
        if c.waterfall == "intracranial":
            # cerebral autoregulation: the bed's resistance follows the flow it would carry
            # at its resting resistance, within its range of dilation and constriction
            s_b = autoreg["brain"]
            if myogenic_ref is None:
                rhs["autoregulation_brain"] = 1.0 - s_b
            else:
                br = hd.brain
                target = head_laws.autoregulation_target(
                    Qk / head_ref("head.brain"),
                    P.get("head.brain.autoregulation_min", br.autoregulation_min),
                    P.get("head.brain.autoregulation_max", br.autoregulation_max))
                rhs["autoregulation_brain"] = (target - s_b) / P.get(
                    "head.brain.autoregulation_time_constant", br.autoregulation_time_constant)
            Qk = Qk / s_b
        flows[k] = Qk
        rhs[f"V_{c.source}"] = rhs[f"V_{c.source}"] - Qk
        rhs[f"V_{c.target}"] = rhs[f"V_{c.target}"] + Qk

    # --- baroreflex -------------------------------------------------------------------
    # Baroreceptors sense wall stretch, i.e. transmural pressure: the carotid sinus sits
    # at atmospheric pressure, the aortic arch inside the thorax, so intrathoracic
    # pressure (and pressure breathing) does not stretch the arch.
    w = P.get("reflex.carotid_weight", spec.reflex.carotid_weight)
    # a neck chamber (input neck, mmHg gauge; suction < 0) reaches the tissue around the
    # carotid sinus in part, and more of a positive than of a negative pressure
    neck = u_syms["neck"]
    neck_at_sinus = ca.if_else(
        neck < 0, P.get("reflex.neck_suction_transmission", spec.reflex.neck_suction_transmission) * neck,
        P.get("reflex.neck_pressure_transmission", spec.reflex.neck_pressure_transmission) * neck)
    p_baro = w * (p_carotid - neck_at_sinus) + (1 - w) * (p_arch - p_ext[spec.arch_compartment])
    p_set = P.get("reflex.p_set", 90.0, always=True)
    cp = spec.reflex.cardiopulmonary_compartment
    # the cardiopulmonary receptors: the central venous transmural pressure against rest
    # (zero in the pass that finds the resting references)
    d_cp = 0.0 if (cp is None or myogenic_ref is None) else p_tm[cp] - myogenic_ref[CARDIOPULMONARY]

    # the pulse pressure against rest: paths that sense systolic rather than mean
    # pressure see p_baro + pulse_weight * (pulse - pulse at rest)
    # (beat-averaged only: the pulsatile model's instantaneous pressure reaches the chain)
    d_pulse = 0.0 if (PULSE not in (myogenic_ref or {}) or fidelity != "beat-averaged") else pulse - myogenic_ref[PULSE]

    def sensed_input(e):
        """What effector ``e``'s curve sees: p_baro, its pulse share and its cardiopulmonary share."""
        es = spec.reflex.effectors[e]
        inp = p_baro
        if es.pulse_weight != 0:
            inp = inp + P.get(f"reflex.effectors.{e}.pulse_weight", es.pulse_weight) * d_pulse
        if es.cardiopulmonary_gain != 0 and cp is not None:
            inp = inp + P.get(f"reflex.effectors.{e}.cardiopulmonary_gain", es.cardiopulmonary_gain) * d_cp
        return inp

    def delayed(name, D, inp):
        """``inp`` through the delay chain ``name`` of total delay D (s)."""
        tau_stage = ca.fmax(D / n_baro, 1e-3)
        prev = inp
        for k, y in enumerate(chain[name]):
            rhs[f"baro_{name}_{k + 1}"] = (prev - y) / tau_stage
            prev = y
        return prev

    for e in EFFECTORS:
        es = spec.reflex.effectors[e]
        sensed = delayed(e, P.get(f"reflex.effectors.{e}.delay", es.delay), sensed_input(e))
        target = reflex.static_curve(es, sensed, p_set)
        if e == "hr" and es.vagal_fraction > 0:
            # the static response is shared: a fraction f by the fast vagal path, the rest
            # by the slow sympathetic path (the state ``hr``)
            f_v = P.get("reflex.effectors.hr.vagal_fraction", es.vagal_fraction)
            sensed_v = delayed("hr_vagal", P.get("reflex.effectors.hr.vagal_delay", es.vagal_delay), sensed_input(e))
            target_v = f_v * (reflex.static_curve(es, sensed_v, p_set) - es.rest)
            rhs["hr_vagal"] = (target_v - hr_vagal) / P.get(
                "reflex.effectors.hr.vagal_time_constant", es.vagal_time_constant
            )
            target = es.rest + (1 - f_v) * (target - es.rest)
        rhs[e] = (target - eff[e]) / P.get(f"reflex.effectors.{e}.time_constant", es.time_constant)

    # --- suit -------------------------------------------------------------------------
    for b in spec.suit.bladders:
        prev = u_syms[f"suit_cmd_{b}"]
        n_s = len(suit_chain[b])
        for k, y in enumerate(suit_chain[b]):
            rhs[f"suit_{b}_delay_{k + 1}"] = (prev - y) / (spec.suit.delay / n_s)
            prev = y
        rhs[f"suit_{b}"] = suit_laws.bladder_rate(spec.suit, prev, bladder[b])

    # --- oxygen reserves of the retina and the brain ------------------------------------
    head_out = {}
    if hd is not None:
        iop = P.get("head.intraocular_pressure", hd.intraocular_pressure)
        retinal_pp = head_laws.beat_mean_excess(p_eye, pulse, iop)
        q_cerebral = next(flows[k] for k, c in spec.connections.items() if c.waterfall == "intracranial")
        s_r = autoreg["retina"]
        ratio = retinal_pp / head_ref("head.retina")
        if myogenic_ref is None:
            rhs["autoregulation_retina"] = 1.0 - s_r
        else:
            # retinal autoregulation (the retina's flow does not feed back on the circulation)
            rt = hd.retina
            target = head_laws.autoregulation_target(
                ratio, P.get("head.retina.autoregulation_min", rt.autoregulation_min),
                P.get("head.retina.autoregulation_max", rt.autoregulation_max))
            rhs["autoregulation_retina"] = (target - s_r) / P.get(
                "head.retina.autoregulation_time_constant", rt.autoregulation_time_constant)
        flow_fraction = {"retina": ratio / s_r, "brain": q_cerebral / head_ref("head.brain")}
        for tissue, x_name in (("retina", "vision_reserve"), ("brain", "brain_reserve")):
            r = reserve[x_name]
            if myogenic_ref is None:
                rhs[x_name] = 1.0 - r
            else:
                res = getattr(hd, tissue)
                rhs[x_name] = head_laws.reserve_rate(
                    r, flow_fraction[tissue], P.get(f"head.{tissue}.buffer_time", res.buffer_time),
                    P.get(f"head.{tissue}.extraction_reserve", res.extraction_reserve))
        thr = {s: P.get(f"head.retina.{s}_reserve", v) for s, v in hd.retina.thresholds.items()}
        thr["gloc"] = P.get("head.brain.gloc_reserve", hd.brain.thresholds["gloc"])
        head_out = {
            "icp": (icp, "mmHg"),
            "iop": (iop, "mmHg"),
            "retinal_perfusion_pressure": (retinal_pp, "mmHg"),
            "cerebral_perfusion_pressure": (head_laws.beat_mean_excess(p_brain, pulse, icp), "mmHg"),
            "q_cerebral": (q_cerebral, "mL/s"),
            "retinal_flow_fraction": (flow_fraction["retina"], "1"),
            "cerebral_flow_fraction": (flow_fraction["brain"], "1"),
            "vision_reserve": (reserve["vision_reserve"], "1"),
            "brain_reserve": (reserve["brain_reserve"], "1"),
            # symptom indicators: 1 while the reserve is below the symptom's threshold
            "pll": (ca.if_else(reserve["vision_reserve"] < thr["pll"], 1.0, 0.0), "1"),
            "blackout": (ca.if_else(reserve["vision_reserve"] < thr["blackout"], 1.0, 0.0), "1"),
            "gloc": (ca.if_else(reserve["brain_reserve"] < thr["gloc"], 1.0, 0.0), "1"),
        }

    # --- outputs ----------------------------------------------------------------------
    out: dict[str, Any] = {}
    ou: dict[str, str] = {}

    def o(name, expr, unit):
        out[name], ou[name] = expr, unit

    o("gz", gz, "G")
    o("p_heart", p_heart, "mmHg")
    o("p_arch", p_arch, "mmHg")
    o("p_carotid", p_carotid, "mmHg")
    o("neck", neck, "mmHg")
    o("p_eye", p_eye, "mmHg")
    o("p_brain", p_brain, "mmHg")
    # systolic and diastolic pressures: estimated from the pulse pressure (beat-averaged)
    # or equal to the instantaneous pressure (pulsatile: take the beat's extremes)
    o("p_eye_sys", p_eye + 2 * pulse / 3, "mmHg")
    o("p_arch_sys", p_arch + 2 * pulse / 3, "mmHg")
    o("pulse_pressure", pulse, "mmHg")
    o("p_arch_dia", p_arch - pulse / 3, "mmHg")
    o("hr", hr, "1/min")
    o("co", q_left * 60 / 1000, "L/min")
    o("sv", sv_l, "mL")
    o("contractility", contractility, "1")
    o("resistance", f_res, "1")
    o("venous_tone", tone, "1")
    o("p_baro", p_baro, "mmHg")
    o("p_ith", p_ith, "mmHg")
    o("pbg", u_syms["pbg"], "mmHg")
    o("lbnp", u_syms["lbnp"], "mmHg")
    for b in spec.suit.bladders:
        o(f"suit_{b}", bladder[b], "mmHg")
    o("q_right_heart", q_right, "mL/s")
    o("q_left_heart", q_left, "mL/s")
    for k, q in flows.items():
        o(f"q_{k}", q, "mL/s")
    for n in comps:
        o(f"p_{n}", p[n], "mmHg")
        o(f"ptm_{n}", p_tm[n], "mmHg")
    for n in comps:
        o(f"V_{n}", V[n], "mL")
    o("V_lv", lv_volume, "mL")
    if p_lv is not None:
        o("p_lv", p_lv, "mmHg")
    o("blood_volume", sum(V.values()) + lv_volume, "mL")
    for name, (expr, unit) in head_out.items():
        o(name, expr, unit)

    x = ca.vertcat(*[s for _, s, _, _ in xs])
    z = ca.vertcat(*[s for _, s, _, _ in zs]) if zs else ca.SX(0, 1)
    ode = ca.vertcat(*[rhs[n] for n, _, _, _ in xs])
    alg_v = ca.vertcat(*alg) if alg else ca.SX(0, 1)
    u = ca.vertcat(*[u_syms[n] for n in u_names])
    p_sym = ca.vertcat(*P.symbols)
    dae = CirculationDAE(
        spec=spec,
        fidelity=fidelity,
        t=t, x=x, z=z, u=u, p=p_sym, ode=ode, alg=alg_v,
        x_names=[n for n, _, _, _ in xs],
        z_names=[n for n, _, _, _ in zs],
        u_names=u_names,
        p_names=list(P.names),
        x_units=[un for _, _, un, _ in xs],
        z_units=[un for _, _, un, _ in zs],
        u_units=u_units,
        p_values=np.array(P.values, dtype=float),
        outputs={k: ca.SX(v) if not isinstance(v, ca.SX) else v for k, v in out.items()},
        output_units=ou,
        x_nominal=np.array([nm for _, _, _, nm in xs]),
        z_nominal=np.array([nm for _, _, _, nm in zs]),
        parameter_catalogue=dict(P.known),
    )
    return dae, P
