"""The viser browser dashboard (``aersom-twin serve``), the product's main job.

Owns: the real-time loop that runs one shared twin whatever the browsers do (``runtime``), the
3D scene stream (``scene``), the GUI panels (``panels``: status, mission, manual, perception,
contacts, plots, recordings), the battery model shown in the status panel (``battery``) and the
``serve`` subcommand (``_cli``). A leaf: it drives the core only through the public APIs the CLI
uses (sim, control, mission, recording, perception) and nothing imports it.
"""
