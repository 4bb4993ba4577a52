"""Thread count for the numba kernels: a request above the cores numba was started with
(NUMBA_NUM_THREADS, by default the machine's cores) is capped there. Results never depend on
it (fixed work blocks), so the cap changes only the speed."""

from __future__ import annotations

import numba


def use_threads(n: int) -> int:
    """Run the following numba parallel kernels on min(n, NUMBA_NUM_THREADS) threads; that count."""
    n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n
