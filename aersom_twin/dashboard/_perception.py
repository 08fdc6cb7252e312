"""Names the dashboard takes from ``aersom_twin.perception``'s public API, imported when first
used (open3d and friends stay out of ``serve --help`` and of panels that never need them)."""

from __future__ import annotations

import importlib
from typing import Any


def get(name: str) -> Any:
    pkg = importlib.import_module("aersom_twin.perception")
    try:
        return getattr(pkg, name)
    except AttributeError:
        raise ImportError(f"aersom_twin.perception does not export {name!r}") from None
