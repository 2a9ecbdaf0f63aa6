"""
Package names resolved on first use (PEP 562): a package's ``__init__`` imports nothing.

``import crb_stability.ros.sim_node`` had imported the monitor, the vibration estimator and
scipy.signal through the packages' ``__init__`` files (1.1 s, none of it used by sim_node).
"""

import importlib
import sys

__all__ = ['exports']


def exports(package, submodules):
    """
    Return ``(__getattr__, __dir__)`` for ``package``: ``submodules`` {submodule: its names}.

    A name is imported from its submodule when first asked for, then kept in the package.
    """
    where = {name: module for module, names in submodules.items() for name in names}

    def attribute(name):
        module = where.get(name)
        if module is None:
            raise AttributeError(f'module {package!r} has no attribute {name!r}')
        value = getattr(importlib.import_module(f'{package}.{module}'), name)
        setattr(sys.modules[package], name, value)
        return value

    def names():
        return sorted(set(where) | set(vars(sys.modules[package])))

    return attribute, names
