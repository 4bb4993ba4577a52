"""numba's ``njit`` with its on-disk cache where one can be written: the one place dipsim
decides ``cache=True``.

numba looks for a writable cache directory (NUMBA_CACHE_DIR, the package's ``__pycache__``, the
user cache) when a cached function is *defined*, and raises "cannot cache function ...: no
locator available" when there is none (a read-only install): dipsim could not even be imported.
Then the functions are compiled without a cache (the same code, compiled again in each process),
with one warning.
"""

from __future__ import annotations

import warnings

from numba import njit

_caching = True  # False once numba has found no writable cache directory


def jit(**options):
    """``numba.njit(cache=True, **options)``, or without the cache where none can be written."""

    def decorate(fn):
        global _caching
        if _caching:
            try:
                return njit(cache=True, **options)(fn)
            except RuntimeError as err:  # numba: "cannot cache function ...: no locator ..."
                if "no locator available" not in str(err):
                    raise
                _caching = False
                warnings.warn(
                    f"dipsim: numba has no writable cache directory ({err}); compiling without "
                    "a cache (set NUMBA_CACHE_DIR to a writable directory to keep the compiled "
                    "code)",
                    RuntimeWarning,
                    stacklevel=2,
                )
        return njit(**options)(fn)

    return decorate
