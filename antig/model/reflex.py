"""Baroreflex: the seed's steady-state input-output curve with a delayed, low-pass onset.

The sensed pressure is p_baro = w p_carotid + (1 - w) (p_arch - p_ext,arch): baroreceptors
sense wall stretch, so the aortic arch sees its transmural pressure (intrathoracic
pressure and pressure breathing do not stretch it). Each effector (heart
rate, contractility, peripheral resistance, venous tone) sees p_baro through a chain of
``n`` first-order lags of total delay D (a smooth, differentiable stand-in for a pure
delay: the Erlang(n) impulse response has mean D) and follows its static sigmoid curve
(the seed's Fig. 5 input-output relation, Taylor) with its own time constant:

    dy_1/dt = (p_baro - y_1) n / D,   dy_k/dt = (y_{k-1} - y_k) n / D,
    dx/dt = (x_static(y_n) - x) / tau.

x_static(p) = x_min + (x_max - x_min) / (1 + exp((p - p_mid) / width)) rises as pressure
falls (heart rate, contractility, resistance); venous tone, a radius multiplier, falls
(venoconstriction). p_mid puts the resting value at the resting sensed pressure p_set.
"""

from __future__ import annotations

import math

import casadi as ca

from .spec import Effector

__all__ = ["static_curve", "FALLS_WITH_PRESSURE"]

#: Effectors whose value rises when the sensed pressure falls.
FALLS_WITH_PRESSURE = {"hr": True, "contractility": True, "resistance": True, "venous_tone": False}


def static_curve(e: Effector, p, p_set):
    """Steady-state effector value at sensed pressure ``p`` (mmHg), rest at ``p_set``.

    A sigmoid from ``e.minimum`` to ``e.maximum`` of width ``e.width`` whose midpoint is
    placed so that p = p_set gives ``e.rest``; it falls with pressure except for venous
    tone (:data:`FALLS_WITH_PRESSURE`).

    Parameters
    ----------
    e : Effector
        The effector's limits, resting value and width (mmHg).
    p : float or casadi expression
        Sensed (delayed) baroreceptor pressure, mmHg.
    p_set : float or casadi expression
        Resting sensed pressure, mmHg.

    Returns
    -------
    float or casadi expression
        The effector value in its unit (heart rate 1/min; the others dimensionless
        multipliers).
    """
    lo, hi, rest, k = e.minimum, e.maximum, e.rest, e.width
    if FALLS_WITH_PRESSURE[e.name]:
        p_mid = p_set - k * math.log((hi - rest) / (rest - lo))
        return lo + (hi - lo) / (1 + ca.exp((p - p_mid) / k))
    p_mid = p_set + k * math.log((hi - rest) / (rest - lo))
    return lo + (hi - lo) / (1 + ca.exp(-(p - p_mid) / k))
