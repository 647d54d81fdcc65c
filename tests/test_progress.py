"""The per-iteration progress line of antig solve (antig.ocp.progress)."""

import io
import re

import casadi as ca
import numpy as np
import pytest

from antig.ocp.progress import IterationPrinter


def test_one_line_per_iteration_with_objective_and_violation():
    # min (x0 - p)^2 + x1^2  s.t. x0 + x1 >= 1: optimum x = ((1 + p)/2, (1 - p)/2),
    # f* = (1 - p)^2 / 2 (closed form by the KKT conditions)
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    nlp = {"x": x, "p": p, "f": (x[0] - p) ** 2 + x[1] ** 2, "g": x[0] + x[1]}
    buf = io.StringIO()
    cb = IterationPrinter(2, 1, 1, [1.0], [np.inf], objective_scale=2.0, unit="kPa^2 s", stream=buf)
    S = ca.nlpsol("S", "ipopt", nlp, {"iteration_callback": cb, "ipopt.print_level": 0,
                                      "ipopt.sb": "yes", "print_time": False})
    r = S(x0=[0, 0], p=0.2, lbg=1.0, ubg=np.inf)
    lines = buf.getvalue().splitlines()
    # IPOPT calls back at iteration 0 (the start) and after each of its iterations
    assert len(lines) == S.stats()["iter_count"] + 1
    first = re.search(r"iter +0 +objective +(\S+) kPa\^2 s +constraint violation +(\S+)", lines[0])
    # start x = (0, 0): f = p^2 = 0.04, printed x 2 (the scale); violation 1 - 0 = 1
    assert float(first.group(1)) == pytest.approx(0.08, rel=1e-12)
    assert float(first.group(2)) == pytest.approx(1.0, rel=1e-2)
    last = cb.history[-1]
    assert last[1] == pytest.approx(2.0 * (1 - 0.2) ** 2 / 2, rel=1e-6)
    assert last[2] < 1e-6
    assert float(r["f"]) == pytest.approx((1 - 0.2) ** 2 / 2, rel=1e-6)
