"""The extended unparallel Prandtl-Ishlinskii (EUPI) operator model of Eq.ArmControl.1.

Structure (one chamber), with the normalised input ``z = (x - input_offset) / input_scale``::

    y = a0 z + sum_j b_j G_{gamma_j,1,1}(z)            symmetric part Gamma_CPI (play operators)
             + sum_j delta_j G_{gamma_j,c_j,d_j}(z)    asymmetric part Gamma_UPI
             + sum_{m=2}^{N_w} w_m z^m + w0            polynomial part W
    G_{g,c,d}(z_k) = max(c (z_k - g), min(d (z_k + g), G(z_{k-1})))

Roles. The paper writes Eq.ArmControl.1 as a map length -> pressure. Here the same operator
structure is identified in the physical direction of the isotonic test, chamber pressure ->
chamber length (x = pressure in kPa, y = length in m), because the pressure is the quantity the
test imposes and measures with little noise; the feedforward of Eq.ArmControl.2 is then the exact
inverse of the identified model (desired length -> pressure, :meth:`EUPIModel.inverse_step`),
which has the same memory semantics as the paper's direct model. The fit error is reported in mm.

Identifiability and invertibility. G_{g,kc,kd} = k G_{g,c,d}, so the edge slopes of each
unparallel operator are normalised to ``d_j = 1 / c_j`` (the scale goes into delta_j). With
b_j, delta_j >= 0 every operator is non-decreasing in z, and with ``a0 + W'(z) >= eps > 0`` on the
admissible input range the whole model is strictly increasing there, hence invertible: the
identification enforces exactly these constraints (see ``_identify``).

numpy only.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True, kw_only=True)
class EUPIParams:
    """Parameters of one EUPI model (Eq.ArmControl.1). Thresholds are in normalised input units.

    ``play_thresholds``/``play_weights`` (N_c,): gamma_j, b_j of Gamma_CPI; ``upi_thresholds``,
    ``upi_c``, ``upi_weights`` (N_u,): gamma_j, c_j (d_j = 1/c_j), delta_j of Gamma_UPI;
    ``poly_weights`` (N_w - 1,): w_2..w_Nw; ``a0``, ``w0``; ``input_offset``/``input_scale`` map
    the physical input to z; ``input_range`` (lo, hi) the physical inputs where the model is
    certified monotone (the inverse clamps to it).
    """

    a0: float
    w0: float = 0.0
    play_thresholds: tuple[float, ...] = ()
    play_weights: tuple[float, ...] = ()
    upi_thresholds: tuple[float, ...] = ()
    upi_c: tuple[float, ...] = ()
    upi_weights: tuple[float, ...] = ()
    poly_weights: tuple[float, ...] = ()
    input_offset: float = 0.0
    input_scale: float = 1.0
    input_range: tuple[float, float] = (-math.inf, math.inf)

    def __post_init__(self) -> None:
        if len(self.play_thresholds) != len(self.play_weights):
            raise ValueError("play_thresholds and play_weights must have the same length")
        if not (len(self.upi_thresholds) == len(self.upi_c) == len(self.upi_weights)):
            raise ValueError("upi_thresholds, upi_c and upi_weights must have the same length")
        if any(g < 0 for g in (*self.play_thresholds, *self.upi_thresholds)):
            raise ValueError("operator thresholds gamma_j must be >= 0")
        if any(c <= 0 for c in self.upi_c):
            raise ValueError("edge slopes c_j must be > 0")
        if not self.input_scale > 0:
            raise ValueError("input_scale must be > 0")
        if not self.input_range[0] < self.input_range[1]:
            raise ValueError("input_range must be (lo, hi) with lo < hi")

    @property
    def n_operators(self) -> int:
        return len(self.play_thresholds) + len(self.upi_thresholds)

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict) -> "EUPIParams":
        known = {f for f in cls.__dataclass_fields__}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown EUPI parameter keys: {sorted(unknown)}")
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()})

    def monotone_slope_min(self, n_grid: int = 201) -> float:
        """min over the input range of a0 + W'(z): the model's guaranteed minimum slope dy/dz."""
        lo, hi = self.input_range
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError("input_range must be finite to certify monotonicity")
        z = (np.linspace(lo, hi, n_grid) - self.input_offset) / self.input_scale
        dw = sum((m + 2) * w * z ** (m + 1) for m, w in enumerate(self.poly_weights))
        return float(np.min(self.a0 + dw))


def _op_step(z: float, g: float, c: float, d: float, prev: float) -> float:
    """One step of G_{g,c,d}: max(c (z - g), min(d (z + g), prev))."""
    lo = c * (z - g)
    hi = d * (z + g)
    v = hi if prev > hi else prev
    return lo if lo > v else v


@dataclass
class EUPIModel:
    """Runtime EUPI model with operator memory. ``step(x)`` advances the memory and returns y;
    ``evaluate(xs)`` runs a whole series from the current memory; ``inverse_step(y)`` returns the
    input x that makes the model output y from the current memory (and commits it)."""

    params: EUPIParams
    _play: np.ndarray = field(init=False, repr=False)
    _upi: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p = self.params
        self._pg = np.asarray(p.play_thresholds, float)
        self._pb = np.asarray(p.play_weights, float)
        self._ug = np.asarray(p.upi_thresholds, float)
        self._uc = np.asarray(p.upi_c, float)
        self._ud = 1.0 / self._uc if self._uc.size else self._uc
        self._uw = np.asarray(p.upi_weights, float)
        self._poly = np.asarray(p.poly_weights, float)
        self.reset()

    # ---- memory -------------------------------------------------------------------------
    def reset(self, x0: float | None = None) -> None:
        """Zero operator memory (the 'virgin' state at z = 0), then apply x0 if given."""
        self._play = np.zeros(self._pg.size)
        self._upi = np.zeros(self._ug.size)
        if x0 is not None:
            self.step(x0)

    @property
    def memory(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the operator outputs (play (N_c,), unparallel (N_u,))."""
        return self._play.copy(), self._upi.copy()

    def set_memory(self, play: np.ndarray, upi: np.ndarray) -> None:
        self._play = np.array(play, float).reshape(self._pg.shape)
        self._upi = np.array(upi, float).reshape(self._ug.shape)

    # ---- forward ------------------------------------------------------------------------
    def _z(self, x: float) -> float:
        return (float(x) - self.params.input_offset) / self.params.input_scale

    def _ops(self, z: float) -> tuple[np.ndarray, np.ndarray]:
        play = np.maximum(z - self._pg, np.minimum(z + self._pg, self._play))
        upi = np.maximum(self._uc * (z - self._ug), np.minimum(self._ud * (z + self._ug), self._upi))
        return play, upi

    def _poly_val(self, z: float) -> float:
        p = self.params
        return p.a0 * z + float(sum(w * z ** (m + 2) for m, w in enumerate(self._poly))) + p.w0

    def _output(self, z: float, play: np.ndarray, upi: np.ndarray) -> float:
        return self._poly_val(z) + float(self._pb @ play) + float(self._uw @ upi)

    def peek(self, x: float) -> float:
        """Output for input x from the current memory, without committing it."""
        z = self._z(x)
        play, upi = self._ops(z)
        return self._output(z, play, upi)

    def step(self, x: float) -> float:
        """Advance the memory with input x; return the output y."""
        if not math.isfinite(float(x)):
            raise ValueError(f"EUPI input must be finite, got {x!r}")
        z = self._z(x)
        self._play, self._upi = self._ops(z)
        return self._output(z, self._play, self._upi)

    def evaluate(self, xs: np.ndarray) -> np.ndarray:
        """Run a series (n,) from the current memory (which it advances); returns y (n,)."""
        xs = np.asarray(xs, float)
        if xs.ndim != 1:
            raise ValueError(f"evaluate expects a 1-D series, got shape {xs.shape}")
        return np.array([self.step(x) for x in xs])

    # ---- inverse ------------------------------------------------------------------------
    def _slope(self, z: float) -> float:
        """dy/dz at z from the current memory (the edge each operator sits on; one-sided at kinks)."""
        p = self.params
        s = p.a0 + float(sum((m + 2) * w * z ** (m + 1) for m, w in enumerate(self._poly)))
        hi = np.minimum(z + self._pg, self._play)
        s += float(self._pb @ (((z - self._pg) >= hi) | ((z + self._pg) < self._play)))
        hi_u = np.minimum(self._ud * (z + self._ug), self._upi)
        on_lo = (self._uc * (z - self._ug)) >= hi_u
        on_hi = ~on_lo & ((self._ud * (z + self._ug)) < self._upi)
        s += float(self._uw @ (self._uc * on_lo + self._ud * on_hi))
        return s

    def inverse_peek(self, y: float, tol: float = 1e-12) -> float:
        """The input x in ``input_range`` whose output from the current memory is y (clamped to
        the range ends when y is outside what the range reaches). Memory is not changed."""
        if not math.isfinite(float(y)):
            raise ValueError(f"EUPI inverse target must be finite, got {y!r}")
        lo_x, hi_x = self.params.input_range
        if not (math.isfinite(lo_x) and math.isfinite(hi_x)):
            raise ValueError("the inverse needs a finite input_range")
        s = self.params.input_scale
        zl, zh = self._z(lo_x), self._z(hi_x)
        fl = self._output(zl, *self._ops(zl)) - y
        fh = self._output(zh, *self._ops(zh)) - y
        if fl >= 0.0:
            return lo_x
        if fh <= 0.0:
            return hi_x
        z = zl + (zh - zl) * (-fl) / (fh - fl)  # secant start
        for _ in range(100):
            play, upi = self._ops(z)
            f = self._output(z, play, upi) - y
            if abs(f) <= tol:
                break
            if f > 0.0:
                zh = z
            else:
                zl = z
            if zh - zl <= 1e-15:
                break
            dz = -f / max(self._slope(z), 1e-12)
            zn = z + dz
            z = zn if zl < zn < zh else 0.5 * (zl + zh)
        return self.params.input_offset + s * z

    def inverse_step(self, y: float) -> float:
        """The input that produces y (see :meth:`inverse_peek`); commits it to the memory."""
        x = self.inverse_peek(y)
        self.step(x)
        return x


def save_params(path: str | Path, models: dict[str, EUPIParams] | list[EUPIParams]) -> None:
    """Write one or several parameter sets as JSON."""
    data = {k: v.to_dict() for k, v in models.items()} if isinstance(models, dict) else [m.to_dict() for m in models]
    Path(path).write_text(json.dumps(data, indent=1))


def load_params(path: str | Path) -> dict[str, EUPIParams] | list[EUPIParams]:
    data = json.loads(Path(path).read_text())
    if isinstance(data, dict):
        return {k: EUPIParams.from_dict(v) for k, v in data.items()}
    return [EUPIParams.from_dict(v) for v in data]
