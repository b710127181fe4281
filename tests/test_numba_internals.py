"""The numba internals flexarm uses (:mod:`flexarm._numba_internals`) are all there and
behave as used; when one moves, the failure names it."""

import pytest

from flexarm import _numba_internals as internals


def test_every_internal_is_as_flexarm_uses_it():
    internals.check()


@pytest.mark.parametrize("attr, name", [
    ("_CacheLocator", "numba.core.caching._CacheLocator"),
    ("_SourceFileBackedLocatorMixin", "numba.core.caching._SourceFileBackedLocatorMixin"),
])
def test_a_moved_internal_is_named(monkeypatch, attr, name):
    monkeypatch.delattr(internals.caching, attr)
    with pytest.raises(internals.NumbaInternalsChanged, match=name.replace(".", r"\.")) as e:
        internals.check()
    assert "pyproject.toml" in str(e.value)


def test_locator_is_registered_first():
    from flexarm._jit import FlexarmCacheLocator

    assert internals.caching.CacheImpl._locator_classes[0] is FlexarmCacheLocator


def test_numba_within_the_pinned_range():
    """pyproject.toml pins numba to the releases tested; the installed one is inside."""
    import re
    from importlib.metadata import requires, version

    from packaging.requirements import Requirement

    (req,) = [Requirement(r) for r in requires("flexarm") if re.match(r"numba\b", r)]
    assert any(s.operator == "<" for s in req.specifier), req  # an upper bound
    assert req.specifier.contains(version("numba")), (req, version("numba"))
