"""`Analysis`, the base of the freud-shaped analyses: results are attributes that ``compute``
sets, so reading one before gives a clear error instead of a bare AttributeError."""

from __future__ import annotations

import functools


def _marking(compute):
    @functools.wraps(compute)
    def run(self, *args, **kwargs):
        out = compute(self, *args, **kwargs)
        self._computed = True
        return out

    return run


class Analysis:
    """Every ``compute*`` method of a subclass marks the instance computed when it returns."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        for name, method in list(vars(cls).items()):
            if name.startswith("compute") and callable(method):
                setattr(cls, name, _marking(method))

    def __getattr__(self, name):  # only for names not found: results not yet computed
        if name.startswith("__") or self.__dict__.get("_computed"):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        raise AttributeError(
            f"{type(self).__name__}.{name}: read before compute(); call compute(...) first"
        )
