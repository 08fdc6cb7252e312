"""Exceptions of the perception package. A ``CloudError`` carries a one-line message meant for a
person (the dashboard shows it as a notification, the CLI prints it)."""

from __future__ import annotations


class CloudError(ValueError):
    """A point cloud cannot be read, filtered or fitted; the message names the problem."""


class SurfaceError(ValueError):
    """A NURBS surface (or its JSON file) is malformed; the message names the problem."""
