"""A circulation DAE with chosen model numbers as parameters, and how its rest state moves.

:func:`parametric_model` builds the DAE with the selected numbers theta (and the resting
references: the myogenic pressures ``connections.<k>.myogenic_ref`` and the head's
``head.<tissue>.rest_perfusion``) as parameters, and the total
derivatives of the parameters, the resting state and the baroreflex set point with
respect to theta by the implicit function theorem on the resting-state equations;
:meth:`ParametricModel.at` re-solves them by Newton's method as an independent check. See
``docs/sensitivity.md`` ("Which parameters").
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import dae as dae_mod
from ..model.dae import CirculationDAE
from ..model.spec import ModelSpec
from ..model.steady import rest_residuals
from ..model.variants import variant_dae
from .params import parameter_unit, resolve_parameters

__all__ = ["ParametricModel", "parametric_model"]


@dataclass
class ParametricModel:
    """A circulation DAE whose parameters include theta, with the rest-state derivatives.

    The resting state is the beat-averaged model's (a Newton solve); a pulsatile DAE
    starts from its mid-diastolic image (:func:`antig.model.dae.pulsatile_start`), and its
    derivatives are those of that affine map.

    Attributes
    ----------
    dae : CirculationDAE
        ``p`` = the DAE's own parameters (walls, ``reflex.p_set``, theta) followed by the
        myogenic reference pressures; ``p_values``, ``x_rest``, ``z_rest`` nominal.
    names : list of str
        theta, full names.
    theta : numpy.ndarray
        Nominal values of theta (internal model units, see ``units``).
    units : list of str
        Unit of each entry of theta (:func:`antig.sensitivity.params.parameter_unit`).
    dp_dtheta : numpy.ndarray
        (n_p, n_theta) total derivative of the parameter vector (theta's own columns,
        ``reflex.p_set`` and the myogenic references through the rest state).
    dx0_dtheta, dz0_dtheta : numpy.ndarray
        (n_x, n_theta), (n_z, n_theta) derivatives of the initial state of ``dae`` (the
        pulsatile one: n_z = 0).
    """

    dae: CirculationDAE
    names: list
    theta: np.ndarray
    units: list
    dp_dtheta: np.ndarray
    dx0_dtheta: np.ndarray
    dz0_dtheta: np.ndarray

    def at(self, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p_values, x_rest, z_rest) at other theta: :func:`antig.model.variants.variant_dae`
        (the one meaning of a parameter change), an independent check of the derivatives.

        Parameters
        ----------
        theta : array_like
            Parameter values, shape ``(len(names),)``, in the units of ``units``.

        Returns
        -------
        p_values : numpy.ndarray
            The parameter vector of ``dae`` with theta, ``reflex.p_set`` and the myogenic
            references (mmHg) updated.
        x_rest, z_rest : numpy.ndarray
            The initial state of ``dae`` at theta (model units; the pulsatile image of the
            resting state, with an empty ``z_rest``, for a pulsatile DAE).

        Raises
        ------
        SteadyStateError
            If no resting state is found at theta.
        """
        v = variant_dae(self.dae, dict(zip(self.names, np.asarray(theta, dtype=float))))
        return v.p_values, v.x_rest, v.z_rest


def parametric_model(spec: ModelSpec, names, where: str = "parameters",
                     fidelity: str = "beat-averaged") -> ParametricModel:
    """Build the DAE with parameters ``names`` and its rest-state derivatives.

    Parameters
    ----------
    spec : ModelSpec
        The model.
    names : str or list of str
        Parameter names (short names allowed, see :func:`resolve_parameters`).
    where : str
        Where the names came from (for the error message).
    fidelity : {"beat-averaged", "pulsatile"}
        The DAE to build (the resting state is always the beat-averaged model's).

    Returns
    -------
    ParametricModel

    Raises
    ------
    SensitivityError
        For an empty request or an unknown parameter name.
    RuntimeError
        If the resting state found does not satisfy the resting-state equations (residual
        above 1e-6).
    ValueError
        For an unknown fidelity.
    """
    if fidelity not in dae_mod.FIDELITIES:
        raise ValueError(f"unknown fidelity {fidelity!r}; choose one of {', '.join(dae_mod.FIDELITIES)}")
    names = resolve_parameters(names, spec, where)
    walls_p = [n for n in names if n.startswith("walls.")]
    free = tuple(n for n in names if n not in walls_p)
    # the build (antig.model.dae.build_dae): the references are parameters after the
    # DAE's own, and its rest model (without them) is the system the resting state solves
    dae = dae_mod.build_dae(spec, fidelity, free)
    base = dae.rest_model
    x0, z0 = base.x_rest, base.z_rest
    ref_out = dae_mod.rest_reference_outputs(spec)
    p_names = dae.p_names

    # --- implicit function theorem on the resting-state equations (of pass 1) ----------
    i_set = base.index("p", "reflex.p_set")
    t_sub = ca.vertcat(base.t, base.u)
    rest_in = ca.vertcat(0.0, ca.DM(base.u_rest()))
    R = rest_residuals(base)
    v = ca.vertcat(base.x, base.z, base.p[i_set])
    th = ca.vertcat(*[base.p[base.index("p", n)] for n in names])
    ptm = ca.vertcat(*[base.outputs[o] for o in ref_out.values()]) if ref_out else ca.SX(0, 1)
    ptm = ca.substitute(ptm, t_sub, rest_in)
    fj = ca.Function("rest_jac", [base.x, base.z, base.p],
                     [R, ca.jacobian(R, v), ca.jacobian(R, th), ca.jacobian(ptm, v), ca.jacobian(ptm, th)])
    res, Rv, Rth, Pv, Pth = (np.array(a) for a in fj(x0, z0, base.p_values))
    if np.abs(res).max() > 1e-6:
        raise RuntimeError(f"rest state residual {np.abs(res).max():.3g}: not a resting state")
    dv = -np.linalg.solve(Rv, Rth)  # (n_x + n_z + 1, n_theta); small and dense
    nx, nz = len(base.x_names), len(base.z_names)
    dref = Pv @ dv + Pth if ref_out else np.zeros((0, len(names)))
    dp = np.zeros((len(p_names), len(names)))
    for j, n in enumerate(names):
        dp[p_names.index(n), j] = 1.0
    dp[p_names.index("reflex.p_set")] = dv[nx + nz]
    for i, k in enumerate(ref_out):
        dp[p_names.index(dae_mod.reference_parameter_name(k))] = dref[i]
    theta = np.array([dae.p_values[p_names.index(n)] for n in names])
    dx0, dz0 = dv[:nx], dv[nx:nx + nz]
    if fidelity == "pulsatile":
        # the pulsatile start is affine in the resting state: its derivative is the map
        # of the derivative minus the map of zero
        start = lambda xx, zz: dae_mod.pulsatile_start(spec, dae, base, xx, zz)  # noqa: E731
        off = start(np.zeros(nx), np.zeros(nz))
        dx0 = np.column_stack([start(dx0[:, j], dz0[:, j]) - off for j in range(len(names))]) \
            if names else np.zeros((len(dae.x_names), 0))
        dz0 = np.zeros((0, len(names)))
    return ParametricModel(dae=dae, names=names, theta=theta, units=[parameter_unit(n, spec) for n in names],
                           dp_dtheta=dp, dx0_dtheta=dx0, dz0_dtheta=dz0)
