"""crb_stability.lazy: a package's names imported from their submodule on first use."""

import sys

import pytest


def test_a_lazy_name_is_its_submodules_imported_once_and_kept(monkeypatch):
    import types
    from crb_stability.lazy import exports
    package, sub = types.ModuleType('lazy_pkg'), types.ModuleType('lazy_pkg.part')
    sub.value, sub.other = object(), object()
    imported = []

    def import_module(name):
        imported.append(name)
        return {'lazy_pkg.part': sub}[name]
    monkeypatch.setitem(sys.modules, 'lazy_pkg', package)
    monkeypatch.setattr('importlib.import_module', import_module)
    attribute, names = exports('lazy_pkg', {'part': ('value', 'other')})
    package.__getattr__ = attribute
    assert attribute('value') is sub.value and imported == ['lazy_pkg.part']
    assert package.value is sub.value                 # kept: not imported again
    assert names() == sorted({'value', 'other'} | set(vars(package)))
    assert 'other' in names() and '__getattr__' in names()
    with pytest.raises(AttributeError, match="^module 'lazy_pkg' has no attribute 'missing'$"):
        attribute('missing')
