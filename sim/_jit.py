"""Compile the pure numpy cores of ``control`` with numba, from outside ``control``.

``control`` imports numpy only, so its update rules cannot decorate themselves. Here each
plain function of the given modules is rebuilt over one shared globals table in which every
other such function is already its compiled dispatcher; numba then resolves calls between
them (``epsilon_greedy`` → ``argmax_ties``) to compiled code. The source stays the single
definition: the compiled and the plain function are the same code object.
"""

from __future__ import annotations

import types
from typing import Any

import numba

__all__ = ["compile_pure"]


def compile_pure(*modules: types.ModuleType) -> types.SimpleNamespace:
    """A namespace with a numba dispatcher for every function defined in ``modules``."""
    shared: dict[str, Any] = {}
    for module in modules:
        shared.update(vars(module))
    compiled: dict[str, Any] = {}
    for module in modules:
        for name, obj in vars(module).items():
            if isinstance(obj, types.FunctionType) and obj.__module__ == module.__name__:
                clone = types.FunctionType(
                    obj.__code__, shared, name, obj.__defaults__, obj.__closure__
                )
                clone.__qualname__ = obj.__qualname__
                clone.__module__ = obj.__module__
                compiled[name] = numba.njit(cache=True)(clone)
    shared.update(compiled)
    return types.SimpleNamespace(**compiled)
