"""Results of a function of one immutable object, remembered by the object's identity.

A study builds the kernel vectors of thousands of variants that share one controller, one
trajectory and one nominal plant *object*. :func:`by_identity` remembers the last results of
a function for the very objects it was called with (``is``, not ``==``: two equal models
may still differ, 0.0 and −0.0, and a frozen pydantic model hashes all of its fields on
every lookup). The cache holds the objects it remembers, so their ids are not reused while
they are in it; array results are returned as copies (the caller may write into them).
"""

from __future__ import annotations

import functools
from collections import OrderedDict
from collections.abc import Callable

import numpy as np

__all__ = ["by_identity"]


def by_identity(maxsize: int = 64) -> Callable:
    """Decorator: remember ``f(obj)`` for the last ``maxsize`` objects ``obj``."""
    def decorate(f):
        memo: OrderedDict[int, tuple[object, object]] = OrderedDict()

        @functools.wraps(f)
        def wrapper(obj):
            hit = memo.get(id(obj))
            if hit is not None and hit[0] is obj:
                memo.move_to_end(id(obj))
                value = hit[1]
            else:
                value = f(obj)
                memo[id(obj)] = (obj, value)
                if len(memo) > maxsize:
                    memo.popitem(last=False)
            return value.copy() if isinstance(value, np.ndarray) else value

        wrapper.cache_clear = memo.clear
        return wrapper
    return decorate
