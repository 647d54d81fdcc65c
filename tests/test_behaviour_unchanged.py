"""The ror-7g collocation NLP, evaluated at a recorded optimum, equals the recorded values.

What this guards: refactorings of ``antig/ocp`` that promise "behaviour unchanged". The
reference ``tests/data/nlp_reference_ror7g.npz`` was written by
``tests/data/make_nlp_reference.py``, first with the library code of commit 66c929d (the
commit before the restructuring of ``antig/ocp`` into one-concept files), then again with
the head circulation of issue 19 (the NLP changed on purpose: new states, waterfalls, the
model's intraocular pressure as ror-7g's threshold) and once more when the resting
references became parameters of the NLP (issue 24), and with causal commands (issue 20); the file's ``commit`` and
``antig_tree`` record the last: it solved ror-7g at
:data:`INTERVALS` intervals and stored the final NLP's primal point x* (= w), its
parameters p and constraint multipliers lam_g*, together with what the NLP of that commit
gave there: f, g, grad f, the Jacobian of g, the Hessian of the Lagrangian f + lam_g' g,
the bounds and the names of p.

The test rebuilds the same NLP with the CURRENT code through the public entry points
(:func:`_api`: ``load_optimization_problem`` then ``ProtectionOCP``; no solve, so it takes
seconds), evaluates the same quantities at the stored (x*, p, lam_g*) and asserts that they
agree. The expected values are therefore another commit's output, not an independent
physical truth: the point of the test is precisely the comparison of two commits (the
same NLP function, the same sparsity, the same bounds). It is not a correctness test of
the model; the solver, model and physiology tests are. That is legitimate here because
"unchanged" is the claim under test. The reference point x* is a genuine optimum (IPOPT's
Solve_Succeeded; the path constraint active, with nonzero multipliers, at 11 of the 72
collocation points), so the curvature terms of
the Hessian and the active rows of the Jacobian are exercised at values that matter.

The test can fail: a scratch copy of 66c929d with one model number of
``models/reference-adult.toml`` changed by 1e-6 relative (the aorta-head resistance, or the
arterial wall constant A) fails three of these tests (p_default by 4e-9 resp. 8e-7, g by
5e-8 resp. 2e-8, beyond 1e-12); :func:`test_reference_detects_a_changed_model` does a
similar perturbation (of one entry of p) on the fly.

If a later commit changes the NLP ON PURPOSE (a model constant, a scaling, the grid),
this test fails; regenerate the reference with ``python tests/data/make_nlp_reference.py``
on that commit and say so in its message.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

#: the problem and grid of the reference (one NLP: no mesh sequence below 80 intervals)
PROBLEM = "ror-7g"
INTERVALS = 24
REFERENCE = Path(__file__).resolve().parent / "data" / "nlp_reference_ror7g.npz"
#: elementwise tolerance: |new - ref| <= RTOL * max(1, |ref|) for every entry (f, g, grad f,
#: the Jacobian's and the Hessian's nonzeros, p). Why this norm: the NLP is scaled so that
#: its entries are O(1) (states, commands, constraint rows, objective / J_ref); the floor 1
#: keeps entries that are (nearly) zero from demanding an impossible relative accuracy, and
#: the relative part keeps the large Jacobian entries (up to 561 here; Hessian up to 42)
#: from hiding a change in the small ones, which a norm scaled by the global max-abs would
#: do. Why 1e-12: the same graph on the same machine reproduces every value bit for bit
#: (difference 0 at 66c929d); a restructured but equivalent build may reorder sums or share
#: subexpressions differently, which changes values by a few ulps (~1e-16 relative, up to
#: ~1e-14 after cancellation: the structured derivatives below, another differentiation
#: path, differ from these by 3e-14), two orders or more below 1e-12; a real change of the
#: NLP moves values far more (the entry walls.arteries.A of p changed by 1e-6 relative
#: moves g by 4e-6, the Jacobian by 2e-6 and the Hessian by 2e-5, in this norm).
RTOL = 1e-12
#: tolerance of IPOPT's default ("structured") derivatives against the reference's automatic
#: ones, same norm: two different computations of the same derivatives (per-point SX
#: derivatives assembled by sparse maps, against CasADi's reverse mode on the whole MX
#: graph) agree to rounding only: 2.6e-14 (Jacobian) and 1.8e-15 (Hessian) at 66c929d;
#: 1e-10 leaves a margin of ~4000; a missing or wrong term shows at its own size.
STRUCTURED_RTOL = 1e-10


def _api():
    """The public entry points this test uses: the ONE place to change their import paths.

    Returns
    -------
    tuple
        ``(load_optimization_problem, ProtectionOCP)``.
    """
    from antig.ocp import ProtectionOCP, load_optimization_problem

    return load_optimization_problem, ProtectionOCP


def build_nlp(intervals: int = INTERVALS, overrides: dict | None = None):
    """The transcription of ``PROBLEM`` as a user builds it (no solve).

    ``[solver] derivatives = "automatic"``: IPOPT's derivative Functions are CasADi's
    automatic derivatives of the MX graph ``tr.nlp`` (no compile, no disk cache), the
    same graph that :func:`nlp_quantities` differentiates.

    Returns
    -------
    ProtectionOCP
        Its ``transcription`` is the NLP (``tr.nlp = {"x", "p", "f", "g"}``, bounds).
    """
    load_optimization_problem, ProtectionOCP = _api()
    ov = {"solver.derivatives": "automatic", **(overrides or {})}
    op = load_optimization_problem(PROBLEM, intervals=intervals, overrides=ov)
    return ProtectionOCP(op)


def nlp_quantities(tr, x, p, lam_g) -> dict:
    """f, g, grad f, jac g and the Lagrangian's Hessian of ``tr.nlp`` at (x, p, lam_g).

    All by CasADi's automatic differentiation of the MX graph (the NLP's own definition,
    not the structured derivatives IPOPT gets by default). The Hessian is of
    f + lam_g' g with respect to x, upper triangle (IPOPT's convention; it is symmetric).

    Returns
    -------
    dict
        ``f`` (float), ``g``, ``grad_f`` (arrays), and for ``jac_g`` and ``hess_lag``:
        ``<name>_shape``, ``<name>_colind``, ``<name>_row`` (compressed-column pattern)
        and ``<name>_data`` (its nonzeros, column-major).
    """
    import casadi as ca

    w, P, f, g = (tr.nlp[k] for k in ("x", "p", "f", "g"))
    lam = ca.MX.sym("lam_g", g.numel())
    H = ca.triu(ca.hessian(f + ca.dot(lam, g), w)[0])
    fun = ca.Function("nlp_reference", [w, P, lam], [f, g, ca.gradient(f, w), ca.jacobian(g, w), H])
    vf, vg, vgf, J, Hv = fun(x, p, lam_g)
    out = {"f": float(vf), "g": np.array(vg).ravel(), "grad_f": np.array(vgf).ravel()}
    for name, m in (("jac_g", J), ("hess_lag", Hv)):
        sp = m.sparsity()
        colind, row = sp.get_ccs()
        out[f"{name}_shape"] = np.array([sp.size1(), sp.size2()])
        out[f"{name}_colind"] = np.asarray(colind, dtype=np.int64)
        out[f"{name}_row"] = np.asarray(row, dtype=np.int64)
        out[f"{name}_data"] = np.array(m.nonzeros(), dtype=float)
    return out


def _assert_close(name, new, ref, rtol=RTOL):
    new, ref = np.atleast_1d(np.asarray(new, dtype=float)), np.atleast_1d(np.asarray(ref, dtype=float))
    assert new.shape == ref.shape, f"{name}: shape {new.shape} != reference {ref.shape}"
    same_inf = np.isinf(ref) & (new == ref)  # bounds: +-inf where unbounded
    err = np.where(same_inf, 0.0, np.abs(new - ref) / np.maximum(1.0, np.abs(ref)))
    err = np.where(np.isnan(err), np.inf, err)
    k = int(np.argmax(err)) if err.size else 0
    assert not err.size or err[k] <= rtol, (
        f"{name}: entry {k} differs by {err[k]:.3e} (relative to max(1, |ref|)) > {rtol:g}: "
        f"new {new[k]!r}, reference {ref[k]!r}")


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def current():
    ocp = build_nlp(INTERVALS)
    return ocp.transcription


def test_reference_file_is_the_documented_problem(reference):
    assert str(reference["problem"]) == PROBLEM
    assert int(reference["intervals"]) == INTERVALS
    assert str(reference["return_status"]) == "Solve_Succeeded"


def test_dimensions_names_and_bounds_unchanged(reference, current):
    tr = current
    assert tr.N == INTERVALS
    assert tr.n_w == reference["x"].size and tr.n_g == reference["lam_g"].size
    assert list(tr.p_names) == [str(s) for s in reference["p_names"]]
    # the bounds are data (no arithmetic on stored values): they must be equal, infinities included
    for key in ("lbx", "ubx", "lbg", "ubg"):
        np.testing.assert_array_equal(getattr(tr, key), reference[key], err_msg=key)
    # the default parameter vector: nominal model numbers, the 1-G resting state (a Newton
    # solve, deterministic), the G and mask-pressure samples of the profile
    _assert_close("p_default", tr.p_default, reference["p_default"])
    np.testing.assert_array_equal(tr.t_grid, reference["t_grid"])


def test_nlp_values_and_derivatives_at_the_recorded_optimum(reference, current):
    new = nlp_quantities(current, reference["x"], reference["p"], reference["lam_g"])
    for name in ("jac_g", "hess_lag"):
        for part in ("shape", "colind", "row"):
            np.testing.assert_array_equal(new[f"{name}_{part}"], reference[f"{name}_{part}"],
                                          err_msg=f"{name} sparsity ({part})")
    for name in ("f", "g", "grad_f", "jac_g_data", "hess_lag_data"):
        _assert_close(name, new[name], reference[name])


def _csc(d, name):
    import scipy.sparse as sp

    n1, n2 = (int(v) for v in d[f"{name}_shape"])
    return sp.csc_matrix((d[f"{name}_data"], d[f"{name}_row"], d[f"{name}_colind"]), shape=(n1, n2))


def _casadi_csc(m):
    import scipy.sparse as sp

    colind, row = m.sparsity().get_ccs()
    return sp.csc_matrix((np.array(m.nonzeros(), dtype=float), row, colind), shape=(m.size1(), m.size2()))


def test_structured_derivatives_agree_with_the_reference(reference, current):
    """IPOPT's default derivatives (``derivatives = "structured"``, what ``antig solve``
    uses below 200 intervals) at the reference point equal the reference's automatic
    derivatives to STRUCTURED_RTOL: the restructuring can change how they are assembled
    without touching ``tr.nlp``."""
    x, p, lam = reference["x"], reference["p"], reference["lam_g"]
    opts = current.derivative_options("structured")
    f, grad_f = opts["grad_f"](x, p)
    g, J = opts["jac_g"](x, p)
    H = opts["hess_lag"](x, p, 1.0, lam)
    _assert_close("structured f", float(f), reference["f"], STRUCTURED_RTOL)
    _assert_close("structured grad_f", np.array(grad_f).ravel(), reference["grad_f"], STRUCTURED_RTOL)
    _assert_close("structured g", np.array(g).ravel(), reference["g"], STRUCTURED_RTOL)
    for name, m in (("jac_g", J), ("hess_lag", H)):
        ref = _csc(reference, name)
        new = _casadi_csc(m)
        assert new.shape == ref.shape, name
        # on the union of the two patterns (explicit zeros may differ between the two paths)
        d = (new - ref).tocoo()
        scale = np.maximum(1.0, np.abs(np.asarray(ref[d.row, d.col]).ravel()))
        err = np.abs(d.data) / scale
        assert not err.size or err.max() <= STRUCTURED_RTOL, (
            f"structured {name}: entry ({d.row[err.argmax()]}, {d.col[err.argmax()]}) differs by "
            f"{err.max():.3e} > {STRUCTURED_RTOL:g}")


def test_reference_detects_a_changed_model(reference, current):
    """The check above is not vacuous: a 1e-6 relative change of one wall constant
    (``walls.arteries.A``, one entry of p) moves the NLP's values far beyond RTOL."""
    p = np.array(reference["p"], dtype=float)
    i = list(current.p_names).index("walls.arteries.A")
    p[i] *= 1.0 + 1e-6
    new = nlp_quantities(current, reference["x"], p, reference["lam_g"])
    with pytest.raises(AssertionError):
        _assert_close("g", new["g"], reference["g"])
    with pytest.raises(AssertionError):
        _assert_close("jac_g_data", new["jac_g_data"], reference["jac_g_data"])
