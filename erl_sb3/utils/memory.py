"""The process's allocator setting for large evaluations: freed memory is kept for the next one.

A population's collecting evaluation allocates its rollout and transitions afresh each generation:
gigabytes at population 10^5. glibc's ``malloc`` serves every block over 32 MiB with its own
``mmap`` and unmaps it when freed, so each generation pays a page fault per 4 KiB touched, costly
in a virtual machine. Kept in the heap instead, the blocks of one generation serve the next. At
population 10^5 (``erl_sb3.bench.scaling_point(population=100000, episodes=1)`` in a fresh
process, with and without this first): 9.7 and 9.65 s against 10.43 and 10.45 s, with 10-20% more
peak memory; an earlier form of the evaluation, timed once after its warm-up, 10.9 against 20.1 s.

The cost is that the process keeps its peak heap until it exits, as a long training run does
anyway. The command-line entry points, experiment cells and Ray shards call
:func:`retain_freed_memory`; a Python program may call it once at start.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

#: glibc's ``mallopt`` parameters (malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_MAX = -4


@functools.cache
def retain_freed_memory() -> bool:
    """Have glibc's ``malloc`` serve large blocks from its heap and never give freed memory back
    to the system (``mallopt``: no ``mmap`` blocks, no trimming). True where it took effect;
    False on another C library, where nothing changes."""
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError):  # not glibc: musl and macOS have no mallopt
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # mallopt takes an int; glibc reads the threshold as a size_t, so -1 is "never trim".
    return bool(mallopt(M_MMAP_MAX, 0)) and bool(mallopt(M_TRIM_THRESHOLD, -1))
