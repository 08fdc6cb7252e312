"""aersom-twin: digital twin and mission dashboard of the AeRSoM aerial rigid-soft manipulator."""

__version__ = "0.1.0"
