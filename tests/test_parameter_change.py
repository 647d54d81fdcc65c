"""What a parameter change means (issue 24, item 1; docs/model.md, "A parameter change").

One definition, :func:`antig.model.variants.variant_dae`: a different pilot, whose resting
state, baroreflex set point and resting references (local autoregulation, the head, the
reflex inputs) are recomputed. The independent computation it is checked against is a
fresh build of a model FILE with the changed value: what a user who edits the file gets.
The Python re-solve (``ProtectionOCP.solve(params=...)``), :func:`antig.simulate` and the
post-optimal sensitivities (what ``antig sensitivity`` runs) all go through it; before, the
Python re-solve held the references at their nominal values and its dJ/dp came out 2.0-2.3
times the CLI's.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from antig.model import load_model
from antig.model.dae import build_dae, reference_parameter_name, rest_reference_outputs
from antig.model.variants import variant_dae
from antig.profiles import GProfile
from antig.simulate import simulate

VEINS_B = "walls.veins.B"
#: a change large enough that every recomputed quantity moves far beyond the tolerances
FACTOR = 0.9


@pytest.fixture(scope="module")
def nominal():
    return build_dae(load_model("reference-adult"))


@pytest.fixture(scope="module")
def edited(tmp_path_factory, nominal):
    """The model file with veins B x FACTOR written into it, built from scratch."""
    from antig.datasets import data_dir

    text = (data_dir("models") / "reference-adult.toml").read_text()
    b0 = float(nominal.p_values[nominal.index("p", VEINS_B)])
    new, n = re.subn(r"(\[walls\.veins\]\nA = [^\n]*\nB = \{ value = )[0-9.eE+-]+", rf"\g<1>{FACTOR * b0!r}", text)
    assert n == 1
    path = tmp_path_factory.mktemp("model") / "softer-veins.toml"
    path.write_text(new)
    return build_dae(load_model(path))


def test_variant_is_the_edited_model_file(nominal, edited):
    """variant_dae at veins B x 0.9 = a fresh build of the file with that B: the resting
    state, the set point and every resting reference. Tolerance 1e-6 relative: two Newton
    solves (tolerance 1e-10 on residuals scaled to O(1)) from different starting points."""
    b0 = float(nominal.p_values[nominal.index("p", VEINS_B)])
    v = variant_dae(nominal, {VEINS_B: FACTOR * b0})
    assert v.p_names == edited.p_names
    np.testing.assert_allclose(v.p_values, edited.p_values, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(v.x_rest, edited.x_rest, rtol=1e-6, atol=1e-8)
    # and the references did move (the check is not vacuous): by 1-10 %
    for k in rest_reference_outputs(nominal.spec):
        i = nominal.index("p", reference_parameter_name(k))
        assert abs(v.p_values[i] / nominal.p_values[i] - 1) > 1e-3, k


def test_held_reference_is_kept(nominal):
    """A reference given in params is held there; the resting state then is the full
    model's at it (its myogenic state is no longer 1)."""
    b0 = float(nominal.p_values[nominal.index("p", VEINS_B)])
    name = reference_parameter_name(next(iter(rest_reference_outputs(nominal.spec))))
    ref0 = float(nominal.p_values[nominal.index("p", name)])
    v = variant_dae(nominal, {VEINS_B: FACTOR * b0, name: ref0})
    assert v.p_values[v.index("p", name)] == ref0
    free = variant_dae(nominal, {VEINS_B: FACTOR * b0})
    assert not np.allclose(v.x_rest, free.x_rest, rtol=1e-6)


def test_simulate_params_start_at_the_new_rest(nominal, edited):
    """simulate(params=...) and simulate(p=...) (without x0) fly the changed pilot from his
    own resting state: 20 s at 1 G stay at rest (drift < 1e-6 mmHg), at the edited file's
    pressures. Without the recompute (x0 given: the nominal state) the run drifts."""
    b0 = float(nominal.p_values[nominal.index("p", VEINS_B)])
    prof = GProfile([0.0, 20.0], [1.0, 1.0])
    ref = simulate(edited, prof, t_end=20.0, dt=1.0)
    by_name = simulate(nominal, prof, t_end=20.0, dt=1.0, params={VEINS_B: FACTOR * b0})
    pv = nominal.p_values.copy()
    pv[nominal.index("p", VEINS_B)] = FACTOR * b0
    by_vector = simulate(nominal, prof, t_end=20.0, dt=1.0, p=pv)
    for r in (by_name, by_vector):
        assert np.ptp(r["p_arch"]) < 1e-6
        np.testing.assert_allclose(r["p_arch"], ref["p_arch"], atol=1e-5)
        np.testing.assert_allclose(r["p_eye"], ref["p_eye"], atol=1e-5)
    stale = simulate(nominal, prof, t_end=20.0, dt=1.0, p=by_name.dae.p_values, x0=nominal.x_rest)
    assert np.ptp(stale["p_arch"]) > 0.1
    with pytest.raises(ValueError, match="not both"):
        simulate(nominal, prof, params={VEINS_B: b0}, p=pv)


def test_python_resolve_matches_the_sensitivity(monkeypatch):
    """dJ*/dp of ror-7g (30 intervals: coarser causal grids are infeasible) by central differences of ProtectionOCP.solve(params=)
    re-solves equals the post-optimal (KKT) dJ*/dp that ``antig sensitivity`` reports.
    Step 1e-3 relative: the active set holds over several per cent (docs/sensitivity.md), so
    the O(h^2) truncation is ~1e-6; IPOPT at 1e-12 keeps the re-solves' noise at ~1e-8 of
    J over the step. Tolerance 1e-4 relative (issue 24). The two meanings of a change
    differed by a factor 2.0-2.3 here."""
    import antig.sensitivity.optimal as so
    from antig.ocp import ProtectionOCP, load_optimization_problem

    monkeypatch.setattr(so, "SENSITIVITY_TOL", 1e-12)
    # the same NLP on both sides: no back-off (the sensitivity's solve would raise the
    # threshold by the re-simulated shortfall and hold that shift in its re-solves)
    plain = ProtectionOCP.solve
    monkeypatch.setattr(ProtectionOCP, "solve", lambda self, *a, **k: plain(self, *a, **{"backoff": False, **k}))
    ov = {"solver.tol": 1e-12}
    op = load_optimization_problem("ror-7g", 30, overrides=ov)
    sens = so.optimal_sensitivity(op, params=VEINS_B, intervals=30, fixed_schedule_margin=False)
    assert sens.kkt.valid[0], sens.kkt.reasons
    ocp = ProtectionOCP(op)
    r0 = ocp.solve(backoff=False)
    b0 = float(ocp.dae.p_values[ocp.dae.index("p", VEINS_B)])
    h = 1e-3 * b0
    J = [ocp.solve(params={VEINS_B: b0 + s * h}, warm_start=r0, backoff=False).objective for s in (1, -1)]
    fd = (J[0] - J[1]) / (2 * h)
    assert r0.objective == pytest.approx(sens.objective, rel=1e-8)
    assert fd == pytest.approx(sens.dJ[0], rel=1e-4)
