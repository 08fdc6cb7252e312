"""System identification of the twin from recordings: a strict spec (``spec``) names parameters
with bounds and recordings; ``solve.calibrate`` re-flies each recording's mission with candidate
parameters (``rollout``) and fits them by bounded least squares to the recorded pose or to summary
statistics of the pose error; ``report`` writes the parameter file, the report and the figure.
CLI: ``aersom-twin calibrate``.

Imports params, params_file, safe_yaml, mission, recording and sweep (its process pool context).
"""

from aersom_twin._lazy import lazy_exports

_EXPORTS = {  # submodule -> the names it defines, imported on first use
    "solve": ("CalibrationCancelled", "CalibrationResult", "Estimate", "Progress", "calibrate"),
    "spec": ("CalibrationSpec", "SpecError", "load_spec", "parse_spec"),
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

__all__ = ["CalibrationCancelled", "CalibrationResult", "CalibrationSpec", "Estimate", "Progress", "SpecError",
           "calibrate", "load_spec", "parse_spec"]
