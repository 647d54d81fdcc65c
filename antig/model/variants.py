"""What a parameter change means: a new pilot, with his own resting state, set point and
autoregulation references (``docs/model.md``, "A parameter change")."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .dae import CirculationDAE, pulsatile_start, reference_parameter_name, rest_reference_outputs
from .steady import SteadyStateError, rest_state

__all__ = ["variant_dae", "RECOMPUTED"]

#: what a new parameter value recomputes (unless given in ``params`` too, which holds it)
RECOMPUTED = ("the resting state (1 G, seated, no suit)", "the baroreflex set point reflex.p_set",
              "the resting references of local autoregulation, the head and the reflex inputs")


def variant_dae(dae: CirculationDAE, params: dict[str, float]) -> CirculationDAE:
    """A copy of ``dae`` at new parameter values: a different pilot at rest.

    The one meaning of a parameter change in antig (the CLI, Python re-solves,
    :func:`antig.simulate`, sweeps and sensitivities all use it): the resting state, the
    baroreflex set point ``reflex.p_set`` and the resting references (local
    autoregulation's reference pressures, the head's resting perfusion, the
    cardiopulmonary and pulse references) are recomputed at the new values, as a fresh
    build of a model file with those values would give them. A set point or reference
    named in ``params`` is held at the value given there instead.

    Parameters
    ----------
    dae : CirculationDAE
        From :func:`antig.model.dae.build_dae` (its ``rest_model`` is solved).
    params : dict of str to float
        New values by name of ``dae.p_names`` (model units).

    Returns
    -------
    CirculationDAE
        The copy: new ``p_values``, ``x_rest``, ``z_rest`` and ``rest_model``.

    Raises
    ------
    KeyError
        A name that is not one of ``dae.p_names``.
    ValueError
        A held reference on a pulsatile DAE (its resting state needs the beat-averaged
        model with those references: build one).
    SteadyStateError
        If no resting state is found for the new values.
    """
    unknown = sorted(set(params) - set(dae.p_names))
    if unknown:
        raise KeyError(f"unknown model parameter(s) {', '.join(unknown)}; parameters: {', '.join(dae.p_names)}")
    params = {k: float(v) for k, v in params.items()}
    base = dae.rest_model
    if base is None:
        raise ValueError("this DAE has no rest model: build it with antig.model.dae.build_dae")
    refs = rest_reference_outputs(dae.spec)
    ref_names = {reference_parameter_name(k): k for k in refs}
    held = sorted(set(params) & set(ref_names))
    # the rest model at the full model's current values (a with_parameters copy may have
    # changed some) and the new ones; it has no references, and p_set is solved for
    shared = {n: float(dae.p_values[dae.index("p", n)]) for n in base.p_names
              if n in dae.p_names and n != "reflex.p_set"}
    shared.update({k: v for k, v in params.items() if k in base.p_names and k != "reflex.p_set"})
    b2 = base.with_parameters(**shared)
    guess = (base.x_rest, base.z_rest, float(base.p_values[base.index("p", "reflex.p_set")]))
    x0, z0, p_set = _walked_rest_state(base, b2, shared, guess)
    b2.p_values[b2.index("p", "reflex.p_set")] = p_set
    b2 = replace(b2, x_rest=np.asarray(x0), z_rest=np.asarray(z0))
    y = np.array(b2.output_function(list(refs.values()))(0.0, x0, z0, b2.u_rest(), b2.p_values)).ravel() \
        if refs else np.zeros(0)
    pv = dae.p_values.copy()
    for k, v in shared.items():
        pv[dae.index("p", k)] = v
    pv[dae.index("p", "reflex.p_set")] = p_set
    for k, v in zip(refs, y):
        pv[dae.index("p", reference_parameter_name(k))] = v
    for k, v in params.items():
        pv[dae.index("p", k)] = v  # held (a set point or a reference given)
    d2 = replace(dae, p_values=pv, rest_model=b2)
    if held:
        # held references: the resting state is the full model's at them
        if dae.fidelity != "beat-averaged":
            raise ValueError(f"held references ({', '.join(held)}) need the beat-averaged DAE")
        x0, z0, p_set_h = rest_state(d2, guess=(x0, z0, p_set))
        if "reflex.p_set" not in params:
            d2.p_values[d2.index("p", "reflex.p_set")] = p_set_h
    if dae.fidelity == "pulsatile":
        return replace(d2, x_rest=pulsatile_start(dae.spec, dae, b2, x0, z0), z_rest=np.zeros(0))
    return replace(d2, x_rest=np.asarray(x0), z_rest=np.asarray(z0))


def _walked_rest_state(base, b2, values, guess):
    """Newton from the nominal resting state; when a full step misses (the valves' closed
    branch can throw it far), walk to the new values in 2, 4, then 8 equal parameter
    steps, each started from the last state."""
    try:
        return rest_state(b2, guess=guess)
    except SteadyStateError:
        nominal = {k: float(base.p_values[base.index("p", k)]) for k in values}
        for steps in (2, 4, 8):
            try:
                g = guess
                for j in range(1, steps + 1):
                    dj = base.with_parameters(**{k: nominal[k] + j / steps * (v - nominal[k]) for k, v in values.items()})
                    g = rest_state(dj, guess=g)
                return g
            except SteadyStateError:
                if steps == 8:
                    raise
