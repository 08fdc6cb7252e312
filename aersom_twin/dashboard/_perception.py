"""Names the dashboard takes from ``aersom_twin.perception`` (its public API; the package's
submodules are looked in only for names the package has not exported yet)."""

from __future__ import annotations

import importlib
from typing import Any

_SUBMODULES = ("_cloud", "_contact", "_camera", "_blade", "_frames", "_fit", "_nurbs", "_errors")


def get(name: str) -> Any:
    pkg = importlib.import_module("aersom_twin.perception")
    if hasattr(pkg, name):
        return getattr(pkg, name)
    for sub in _SUBMODULES:
        try:
            mod = importlib.import_module(f"aersom_twin.perception.{sub}")
        except ImportError:
            continue
        if hasattr(mod, name):
            return getattr(mod, name)
    raise ImportError(f"aersom_twin.perception has no {name!r}")
