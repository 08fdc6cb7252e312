"""Monte Carlo sweeps of missions: a strict sweep file (``spec``: missions x grid cells x seeds,
each a ``SweepTask`` with a stable id), run on a local process pool or on Ray (``engine``,
``_ray``), one ``RunRow`` per run journaled as it finishes (``results``: ``rows.jsonl``,
``results.parquet``, ``summary.json`` with bootstrap and Wilson intervals from ``stats``).
CLI: ``aersom-twin sweep SWEEP.yaml``.

The mission runner is reached only through ``_run_one.run_one``. Imports mission, params and
(for recordings) recording; Ray only inside the Ray backend.
"""

from aersom_twin._lazy import lazy_exports

_EXPORTS = {  # submodule -> the names it defines, imported on first use
    "_run_one": ("RunOptions", "RunRow", "run_one"),
    "engine": ("LocalBackend", "SweepOutcome", "run_sweep"),
    "spec": ("SweepError", "SweepSpec", "SweepTask", "load_sweep", "parse_sweep_text"),
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

__all__ = ["LocalBackend", "RunOptions", "RunRow", "SweepError", "SweepOutcome", "SweepSpec", "SweepTask",
           "load_sweep", "parse_sweep_text", "run_one", "run_sweep"]
