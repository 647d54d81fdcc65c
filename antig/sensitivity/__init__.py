"""Sensitivities of simulations and of optimal suit schedules to model parameters.

* :mod:`~antig.sensitivity.params`: which parameters (names, short names, units);
* :mod:`~antig.sensitivity.model`: the DAE with those parameters and the total
  derivatives of its rest state, baroreflex set point and autoregulation references;
* :mod:`~antig.sensitivity.simulation`: d y(t)/d theta by forward sensitivities of the
  integrator, and of scalar summaries (minimum, crossing G);
* :mod:`~antig.sensitivity.kkt`: post-optimal sensitivity of a solved parametric NLP
  (explicit active set, LICQ and second-order checks, envelope cross-check).
"""

from .kkt import KKTSensitivity, ParametricNLPFunctions, classify_constraints, nlp_sensitivity
from .model import ParametricModel, parametric_model
from .params import SensitivityError, parameter_unit, resolve_parameters, valid_parameter_names
from .simulation import SimulationSensitivity, crossing_sensitivity, min_sensitivity, simulation_sensitivity

__all__ = [
    "KKTSensitivity", "ParametricNLPFunctions", "classify_constraints", "nlp_sensitivity",
    "ParametricModel", "parametric_model", "SensitivityError", "parameter_unit", "resolve_parameters",
    "valid_parameter_names", "SimulationSensitivity", "crossing_sensitivity", "min_sensitivity",
    "simulation_sensitivity",
]
