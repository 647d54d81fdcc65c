"""antig.ocp.heap: large blocks come from the heap, not mmap, while IPOPT runs.

Checked with glibc's own accounting (``mallinfo2().hblkhd``: bytes in mmapped blocks), not
with the module's code: a 40-MB array is mmapped outside the context (glibc's threshold is
at most 32 MB), comes from the heap inside it, and is mmapped again after it.
"""

import ctypes

import numpy as np
import pytest

from antig.ocp.heap import heap_tuning_available, solver_heap

pytestmark = pytest.mark.skipif(not heap_tuning_available(), reason="glibc's malloc only")

BYTES = 40_000_000  # above glibc's largest dynamic mmap threshold (32 MiB)


class _MallInfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                               "fsmblks", "uordblks", "fordblks", "keepcost")]


def _mmapped_bytes_of_new_array() -> int:
    libc = ctypes.CDLL("libc.so.6")
    if not hasattr(libc, "mallinfo2"):  # glibc < 2.33
        pytest.skip("mallinfo2 needs glibc 2.33")
    libc.mallinfo2.restype = _MallInfo2
    before = libc.mallinfo2().hblkhd
    a = np.ones(BYTES // 8)
    grown = libc.mallinfo2().hblkhd - before
    del a
    return grown


def test_large_blocks_come_from_the_heap_only_inside_the_context():
    assert _mmapped_bytes_of_new_array() >= BYTES
    with solver_heap() as applied:
        assert applied
        assert _mmapped_bytes_of_new_array() == 0
    assert _mmapped_bytes_of_new_array() >= BYTES  # glibc's default is back


def test_nested_contexts_restore_once_at_the_outermost():
    with solver_heap():
        with solver_heap():
            pass
        assert _mmapped_bytes_of_new_array() == 0  # still inside the outer one
    assert _mmapped_bytes_of_new_array() >= BYTES
