"""Lazy package exports (PEP 562): a package names what it exports and the submodule that defines each;
the submodule is imported on first use, so a command line that needs one light name does not load the
package's heavy dependencies (numba kernels, scipy, viser)."""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(package: str, exports: dict[str, tuple[str, ...]], namespace: dict) -> tuple[Callable, Callable]:
    """(``__getattr__``, ``__dir__``) for the package ``package`` whose module globals are ``namespace``:
    ``exports`` maps each submodule (relative to the package) to the names it defines."""
    where = {name: module for module, names in exports.items() for name in names}

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value  # the next lookup is a plain global
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(where))

    return __getattr__, __dir__
