"""Optimal control of suit schedules: transcription of the circulation DAE to an NLP, IPOPT
solves, re-simulation checks and export.

Importing it limits the BLAS threads of CasADi's bundled OpenBLAS (which MUMPS uses) to
one, unless ``OPENBLAS_NUM_THREADS`` is already set: CasADi loads that library with the
IPOPT plugin, after this import. MUMPS's factorisations of the collocation KKT systems are
not faster with more threads on this 2-core machine (0.345 s against 0.359 s per
factorisation at 100 intervals), but the idle threads spin: with another process on the
other core a solve took twice the wall time (benchmarks/README.md). numpy's own OpenBLAS
is loaded before and keeps its setting.
"""

import os as _os

_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
