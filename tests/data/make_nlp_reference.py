"""Write ``tests/data/nlp_reference_ror7g.npz``, the reference of ``tests/test_behaviour_unchanged.py``.

Run from the repository root on the commit whose NLP is the reference::

    PYTHONPATH=. python tests/data/make_nlp_reference.py

It builds ror-7g at ``INTERVALS`` (24) intervals exactly as the test does
(``build_nlp`` of the test module: ``load_optimization_problem("ror-7g", intervals=24,
overrides={"solver.derivatives": "automatic"})`` then ``ProtectionOCP``; one NLP, no mesh
sequence below 80 intervals), solves it (``ProtectionOCP.solve()``: IPOPT from the
standard-valve simulation, then the re-simulation check and any local back-off), takes the
FINAL NLP solve of the result (``result.nlp_solution``: x* = w, p, lam_g*; and
``result.transcription``), and stores, at that point, what the test's
``nlp_quantities`` computes with this commit's code:

* ``x``, ``p``, ``lam_g`` (and ``lam_x``, ``lbg_solve``, ``ubg_solve``: the bounds of that
  solve, which differ from the built ones if a back-off raised the threshold; for
  information);
* ``f``, ``g``, ``grad_f``; the Jacobian of g (``jac_g_shape``, ``jac_g_colind``,
  ``jac_g_row``, ``jac_g_data``: compressed columns) and the upper triangle of the Hessian
  of f + lam_g' g w.r.t. x (``hess_lag_*``, the same layout);
* the built bounds ``lbx``, ``ubx``, ``lbg``, ``ubg``, ``p_names``, ``p_default`` and
  ``t_grid``;
* provenance: ``problem``, ``intervals``, ``commit``, ``antig_tree`` (git tree of antig/),
  ``casadi``, ``numpy``, ``created``, and the solve's ``return_status``, ``iterations``,
  ``objective`` (unscaled, kPa^2 s) and ``min_margin_mmHg``.

Re-recorded with causal commands (issue 20: a knot at the crossing of 1.5 G, the
commands bounded at 0 before it): objective 58 275.84 kPa^2 s, 24 iterations.
Re-recorded when the resting references became NLP parameters and the resting state the
rest model's (issue 24: one meaning of a parameter change; p gained 8 entries, the initial
state moved by < 4e-8): objective 41 646.65 kPa^2 s (41 646.65 before), 43 iterations.
Re-recorded with the head circulation of issue 19 (the NLP changed on purpose): n_w 3965,
n_g 4036, Solve_Succeeded after 38 iterations, objective 35 130.62 kPa^2 s, margin
0.118 mmHg after a 0.765-mmHg back-off. The first recording, below, was the refactoring's.

The file is written compressed (``numpy.savez_compressed``; 0.27 MB: n_w 3673, n_g 3744,
25 008 Jacobian and 9 049 upper-triangle Hessian nonzeros). The shipped file was recorded
on 14bb175 of the ``behaviour`` branch, whose library code is that of 66c929d
("CompileJob: drop done(), which nothing used"), the commit before the restructuring of
``antig/ocp``: both have the git tree 1497ca18 for ``antig/`` (the file's ``antig_tree``).
The solve took 28 IPOPT iterations (Solve_Succeeded), objective 49 402.41 kPa^2 s,
re-simulated margin -0.27 mmHg (no back-off).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
OUT = HERE / "nlp_reference_ror7g.npz"


def _git(*args) -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def main() -> int:
    import casadi as ca

    sys.path.insert(0, str(ROOT / "tests"))
    import test_behaviour_unchanged as T

    t0 = time.perf_counter()
    ocp = T.build_nlp(T.INTERVALS)
    build_s = time.perf_counter() - t0
    res = ocp.solve()
    sol, tr = res.nlp_solution, res.transcription
    assert tr is ocp.transcription, "the final solve is not the problem's own NLP (elastic?)"
    if res.solver["return_status"] != "Solve_Succeeded":
        raise SystemExit(f"IPOPT: {res.solver['return_status']}; not a reference point")
    q = T.nlp_quantities(tr, sol["w"], sol["p"], sol["lam_g"])
    data = {
        "problem": np.array(T.PROBLEM), "intervals": np.array(T.INTERVALS),
        "commit": np.array(_git("rev-parse", "HEAD")), "antig_tree": np.array(_git("rev-parse", "HEAD:antig")),
        "casadi": np.array(ca.__version__), "numpy": np.array(np.__version__),
        "created": np.array(time.strftime("%Y-%m-%dT%H:%M:%S%z")),
        "return_status": np.array(res.solver["return_status"]), "iterations": np.array(res.solver["iterations"]),
        "objective": np.array(res.objective), "min_margin_mmHg": np.array(res.min_margin_mmHg),
        "backoff_mmHg": np.array(res.solver["backoff_mmHg"]),
        "x": sol["w"], "p": sol["p"], "lam_g": sol["lam_g"], "lam_x": sol["lam_x"],
        "lbg_solve": sol["lbg"], "ubg_solve": sol["ubg"],
        "lbx": tr.lbx, "ubx": tr.ubx, "lbg": tr.lbg, "ubg": tr.ubg,
        "p_names": np.array(list(tr.p_names)), "p_default": tr.p_default, "t_grid": tr.t_grid,
        **q,
    }
    # the compressed-column indices fit in int32 (smaller file); the test compares values
    for k in list(data):
        if k.endswith(("_colind", "_row")):
            data[k] = data[k].astype(np.int32)
    np.savez_compressed(OUT, **data)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1e6:.2f} MB): n_w {tr.n_w}, n_g {tr.n_g}, "
          f"nnz jac_g {q['jac_g_data'].size}, nnz triu hess_lag {q['hess_lag_data'].size}; "
          f"{res.solver['return_status']} after {res.solver['iterations']} iterations, objective "
          f"{res.objective:.6f} kPa^2 s, margin {res.min_margin_mmHg:.4f} mmHg, back-off "
          f"{res.solver['backoff_mmHg']:.3f} mmHg; build {build_s:.1f} s, total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
