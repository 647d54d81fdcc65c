"""The fast-path variants of the antig solve that the ``solve`` benchmark compares.

Each variant is one change against ``default`` (what ``antig solve`` does today: the
per-interval Radau function as an SX graph, mapped serially over the intervals inside
an MX NLP, exact Hessian, IPOPT + MUMPS, ``mu_strategy adaptive``, ``perturb_always_cd``,
initial guess from a simulation of the standard G-valve). The hooks are
``build_transcription(..., parallelization=, interval_hook=)`` and
``make_solver(tr, options=)``.
"""

from __future__ import annotations

from typing import Any

__all__ = ["VARIANTS", "HOOKS", "jit_hook"]

#: flags for gcc when per-interval functions are compiled; -O1 compiles in a fraction of
#: the -O2/-O3 time on expression-heavy code and runs nearly as fast
JIT_FLAGS = ["-O1"]


def jit_hook(F):
    """The per-interval function compiled to C by CasADi's ``jit`` (gcc, via "shell").

    ``der_options`` carries the same options to the derivative functions IPOPT's exact
    Hessian needs (forward, reverse and forward-over-reverse), two levels deep, so those
    are compiled too. CasADi compiles in a temporary folder: the compile cost is paid in
    every process (see the README on caching).
    """
    import atexit
    import shutil
    import tempfile

    import casadi as ca

    # compile in a temporary folder (removed at exit), not in the working directory
    tmp = tempfile.mkdtemp(prefix="antig-jit-")
    atexit.register(shutil.rmtree, tmp, True)
    base = {"jit": True, "compiler": "shell",
            "jit_options": {"flags": JIT_FLAGS, "verbose": False, "directory": tmp}}
    opts = dict(base, der_options=dict(base, der_options=dict(base)))
    ins = F.sx_in()
    return ca.Function(F.name(), ins, F.call(ins), F.name_in(), F.name_out(), opts)


#: hooks by name (``interval_hook`` key of a variant)
HOOKS = {"jit": jit_hook}

#: name -> what changes (keys: description, solver_options, parallelization,
#: interval_hook, guess)
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {"description": "antig solve today: SX interval function, map serial, exact Hessian, "
                               "mu adaptive, perturb_always_cd, standard-valve guess"},
    "expand": {"description": "expand the whole MX NLP into SX (nlpsol expand=True)",
               "solver_options": {"expand": True}},
    "thread": {"description": "Function.map over intervals with 'thread' (2 threads)",
               "parallelization": "thread"},
    "jit": {"description": "per-interval function and its derivatives compiled with gcc -O1 (jit)",
            "interval_hook": "jit"},
    "lbfgs": {"description": "limited-memory Hessian (L-BFGS) instead of the exact Hessian",
              "solver_options": {"ipopt.hessian_approximation": "limited-memory"}},
    "mu-monotone": {"description": "mu_strategy monotone (IPOPT's default) instead of adaptive",
                    "solver_options": {"ipopt.mu_strategy": "monotone"}},
    "no-perturb-cd": {"description": "without perturb_always_cd (IPOPT's default inertia correction)",
                      "solver_options": {"ipopt.perturb_always_cd": "no"}},
    "guess-rest": {"description": "initial guess: 1-G resting state everywhere, commands 0",
                   "guess": "rest"},
    "guess-none": {"description": "initial guess: simulation without suit, commands 0",
                   "guess": "none"},
}
