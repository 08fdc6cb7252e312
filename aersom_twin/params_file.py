"""Parameter files: a YAML overrides file turned into a ``RobotParams`` value, strictly.

A parameter file is keyed by section (the fields of ``RobotParams``) and field, for example::

    vehicle: {total_mass_kg: 9.3, motor_time_constant_s: 0.055}
    mocap: {latency_s: 0.02}
    sim_arm: {jammed: {bend_straight_Nm_rad: 30.0}}

Fields not named keep the paper's value. Unknown sections or fields, wrong types and values
outside a field's declared range are refused before anything runs, with the file, the key path
and the allowed range named (``ParamsFileError``). The same checks read the bundle recorded in an
MCAP (``robot_from_dict``), so a replay flies the robot that was recorded.

Ranges: a field whose paper value is positive must stay positive, one that is zero must stay
non-negative and one that is negative must stay non-positive (masses, times, rates, stiffnesses
and vacuum pressures keep their sign), fractions lie in [0, 1], counts are at least 1; a few
fields have the explicit ranges of ``_EXPLICIT_RANGES``. Numbers are finite unless the paper's
value is infinite (a layer without hardening).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import reprlib
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aersom_twin.params import PAPER_ROBOT, RobotParams
from aersom_twin.safe_yaml import YamlError, load_yaml

# Bounds for fields the sign rule says too little about: (min, max), both inclusive.
_EXPLICIT_RANGES: dict[str, tuple[float, float]] = {
    "vehicle.tilt_deg": (0.0, 60.0),
    "vehicle.total_mass_kg": (0.5, 100.0),
    "manipulator.angle_limit_deg": (0.0, 180.0),
    "manipulator.gear_ratio": (0.1, 100.0),
    "sim.physics_rate_hz": (100.0, 10000.0),
    "depth_camera.hfov_deg": (1.0, 179.0),
    "depth_camera.vfov_deg": (1.0, 179.0),
    "depth_camera.grazing_start_deg": (0.0, 90.0),
    "depth_camera.grazing_end_deg": (0.0, 90.0),
    "blade.root_twist_deg": (-90.0, 90.0),
    "blade.tip_twist_deg": (-90.0, 90.0),
    "sim_arm.none.hardening_rad": (-math.inf, math.inf),
    "sim_arm.unjammed.hardening_rad": (-math.inf, math.inf),
    "sim_arm.jammed.hardening_rad": (-math.inf, math.inf),
}
_FRACTION_WORDS = ("fraction", "dropout", "thickness", "camber", "subpixel")
_MAX_FILE_BYTES = 1 << 20
_INF_WORDS = ("inf", "+inf", "-inf", ".inf", "-.inf")


class ParamsFileError(ValueError):
    """A parameter file (or a recorded bundle) that cannot be used; the message names the source,
    the key path and what is allowed."""


@dataclass(frozen=True)
class FieldRange:
    """Allowed values of one scalar field (or of each element of a tuple field)."""

    minimum: float
    maximum: float
    exclusive_minimum: bool = False
    allow_inf: bool = False

    def describe(self) -> str:
        lo = "(" if self.exclusive_minimum else "["
        return f"{lo}{self.minimum:g}, {self.maximum:g}]"

    def admits(self, value: float) -> bool:
        if math.isnan(value) or (math.isinf(value) and not self.allow_inf):
            return False
        if self.exclusive_minimum and value <= self.minimum:
            return False
        return self.minimum <= value <= self.maximum


def field_range(key_path: str, default: float | int) -> FieldRange:
    """The declared range of the field at ``key_path`` (``section.field``) whose paper value is ``default``."""
    name = key_path.rsplit(".", 1)[-1]
    allow_inf = isinstance(default, float) and math.isinf(default)
    if key_path in _EXPLICIT_RANGES:
        lo, hi = _EXPLICIT_RANGES[key_path]
        return FieldRange(lo, hi, allow_inf=allow_inf or math.isinf(lo) or math.isinf(hi))
    if isinstance(default, int) and not isinstance(default, bool):
        return FieldRange(1, math.inf)
    if any(word in name for word in _FRACTION_WORDS):
        return FieldRange(0.0, 1.0)
    if default > 0:
        return FieldRange(0.0, math.inf, exclusive_minimum=True, allow_inf=allow_inf)
    if default < 0:
        return FieldRange(-math.inf, 0.0, allow_inf=allow_inf)
    return FieldRange(0.0, math.inf, allow_inf=allow_inf)


def _is_vector_field(default: object) -> bool:
    return isinstance(default, tuple) and all(isinstance(v, (int, float)) for v in default)


def _vector_range(key_path: str, default: tuple) -> FieldRange | None:
    """Positions and offsets (``p_..``, ``.._B_m``) are free; per-axis physical sizes keep their sign."""
    name = key_path.rsplit(".", 1)[-1]
    if name.startswith("p_") or name.endswith(("_B_m", "_M_m", "_I_m")) or "offset" in name or "range" in name:
        return None
    nonzero = [v for v in default if v != 0]
    if nonzero and all(v > 0 for v in nonzero):
        return FieldRange(0.0, math.inf, exclusive_minimum=all(v > 0 for v in default))
    if nonzero and all(v < 0 for v in nonzero):
        return FieldRange(-math.inf, 0.0)
    return None


def _fail(source: str, key_path: str, message: str) -> ParamsFileError:
    where = f"{source}: {key_path}" if key_path else source
    return ParamsFileError(f"{where}: {message}")


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 2, 4, 4, 60, 60


_YAML_EXPONENT_TEXT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE]\d+")  # what YAML 1.1 leaves a string


def _short(value: object) -> str:
    """A bounded repr: a nested or aliased value never prints more than a line."""
    text = _REPR.repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _number(source: str, key_path: str, value: object, default: float | int, rng: FieldRange | None) -> float | int:
    want_int = isinstance(default, int) and not isinstance(default, bool)
    if isinstance(value, str) and value.strip().lower() in _INF_WORDS and not want_int:
        value = -math.inf if value.strip().startswith("-") else math.inf  # how JSON output writes infinity
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if want_int else "a number"
        hint = ""
        if isinstance(value, str) and _YAML_EXPONENT_TEXT.fullmatch(value.strip()):
            hint = " (YAML reads an exponent without its sign as text: write 1.0e+9, not 1.0e9)"
        raise _fail(source, key_path, f"must be {kind}, got {_short(value)}{hint}")
    if want_int and not isinstance(value, int):
        raise _fail(source, key_path, f"must be an integer, got {_short(value)}")
    if isinstance(value, int) and abs(value) > 10**15:
        raise _fail(source, key_path, f"{len(str(abs(value)))}-digit integer is out of range")
    out = int(value) if want_int else float(value)
    if rng is not None and not rng.admits(float(out)):
        raise _fail(source, key_path, f"{_short(value)} is outside the allowed range {rng.describe()}")
    if rng is None and not math.isfinite(float(out)):
        raise _fail(source, key_path, f"{_short(value)} must be finite")
    return out


def _value(source: str, key_path: str, value: object, default: object) -> object:
    if dataclasses.is_dataclass(default) and not isinstance(default, type):
        return _section(source, key_path, value, default)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise _fail(source, key_path, f"must be true or false, got {_short(value)}")
        return value
    if isinstance(default, (int, float)):
        return _number(source, key_path, value, default, field_range(key_path, default))
    if _is_vector_field(default):
        if not isinstance(value, (list, tuple)):
            raise _fail(source, key_path, f"must be a list of {len(default)} numbers, got {_short(value)}")
        if len(value) != len(default):
            raise _fail(source, key_path, f"must have {len(default)} elements, got {len(value)}")
        rng = _vector_range(key_path, default)
        return tuple(
            _number(source, f"{key_path}[{i}]", v, float(d), rng) for i, (v, d) in enumerate(zip(value, default))
        )
    if isinstance(default, str):
        if not isinstance(value, str):
            raise _fail(source, key_path, f"must be a string, got {_short(value)}")
        return value
    raise _fail(source, key_path, "cannot be set from a parameter file")


def _section(source: str, key_path: str, overrides: object, default: Any) -> Any:
    if not isinstance(overrides, dict):
        raise _fail(source, key_path, f"must be a mapping of field: value, got {_short(overrides)}")
    names = [f.name for f in dataclasses.fields(default)]
    changes = {}
    for key, value in overrides.items():
        path = f"{key_path}.{key}" if key_path else str(key)
        if key not in names:
            allowed = ", ".join(names)
            kind = "section" if not key_path else "field"
            raise _fail(source, path, f"unknown {kind} (allowed: {allowed})")
        changes[key] = _value(source, path, value, getattr(default, key))
    return dataclasses.replace(default, **changes) if changes else default


def robot_from_overrides(
    overrides: object, *, source: str = "parameters", base: RobotParams = PAPER_ROBOT
) -> RobotParams:
    """``base`` with the sections and fields of ``overrides`` (a mapping as in a parameter file) applied."""
    if overrides is None:
        return base
    return _section(source, "", overrides, base)


def load_params(path: str | os.PathLike[str], *, base: RobotParams = PAPER_ROBOT) -> RobotParams:
    """The robot of the parameter file at ``path``: ``base`` (the paper's robot) with its overrides."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > _MAX_FILE_BYTES:
            raise ParamsFileError(f"{p}: {size} bytes is over the {_MAX_FILE_BYTES} byte limit of a parameter file")
        text = p.read_text(encoding="utf-8")
    except ParamsFileError:
        raise
    except FileNotFoundError:
        raise ParamsFileError(f"{p}: no such parameter file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamsFileError(f"{p}: cannot read it ({exc.__class__.__name__}: {exc})") from None
    return parse_params(text, source=str(p), base=base)


def parse_params(text: str, *, source: str = "parameters", base: RobotParams = PAPER_ROBOT) -> RobotParams:
    """The robot of a parameter file's text (see ``load_params``)."""
    try:
        data = load_yaml(text, source=source)
    except YamlError as exc:
        raise ParamsFileError(str(exc)) from None
    if data is None:
        return base
    if not isinstance(data, dict):
        raise ParamsFileError(f"{source}: must be a mapping of section: {{field: value}}, got {_short(data)}")
    return robot_from_overrides(data, source=source, base=base)


def _plain(value: object) -> object:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def robot_to_dict(robot: RobotParams) -> dict[str, Any]:
    """Every field of ``robot`` as plain YAML/JSON values, keyed by section (a full parameter file).
    An infinite value stays a float: YAML writes ``.inf``; JSON writers must allow it or convert it."""
    return _plain(robot)  # type: ignore[return-value]


def robot_from_dict(data: object, *, source: str) -> RobotParams:
    """The robot a full or partial bundle (``robot_to_dict`` output, e.g. from a recording) describes."""
    return robot_from_overrides(data, source=source)


def overrides_of(robot: RobotParams, base: RobotParams = PAPER_ROBOT) -> dict[str, Any]:
    """Only the fields of ``robot`` that differ from ``base``, keyed like a parameter file."""

    def diff(value: Any, ref: Any) -> Any:
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out = {}
            for f in dataclasses.fields(value):
                d = diff(getattr(value, f.name), getattr(ref, f.name))
                if d is not None:
                    out[f.name] = d
            return out or None
        return None if value == ref else _plain(value)

    return diff(robot, base) or {}


def _json_number(value: float) -> object:
    return value if math.isfinite(value) else ("inf" if value > 0 else "-inf")


def _field_schema(key_path: str, default: object) -> dict[str, Any]:
    if dataclasses.is_dataclass(default) and not isinstance(default, type):
        return _object_schema(key_path, default)
    if isinstance(default, bool):
        return {"type": "boolean", "default": default}

    def number_schema(rng: FieldRange | None, is_int: bool, dflt: float) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "integer" if is_int else "number", "default": _json_number(dflt)}
        if rng is not None:
            if math.isfinite(rng.minimum):
                out["exclusiveMinimum" if rng.exclusive_minimum else "minimum"] = rng.minimum
            if math.isfinite(rng.maximum):
                out["maximum"] = rng.maximum
            if rng.allow_inf:  # JSON has no infinity: the loader also takes these words
                number = {k: v for k, v in out.items() if k != "default"}
                out = {"anyOf": [number, {"enum": list(_INF_WORDS)}], "default": out["default"]}
        return out

    if isinstance(default, (int, float)):
        is_int = isinstance(default, int)
        return number_schema(field_range(key_path, default), is_int, default)
    if _is_vector_field(default):
        rng = _vector_range(key_path, default)
        item = number_schema(rng, False, 0.0)
        item.pop("default")
        return {
            "type": "array",
            "items": item,
            "minItems": len(default),
            "maxItems": len(default),
            "default": [_json_number(float(v)) for v in default],
        }
    return {"type": "string", "default": default}


def _object_schema(key_path: str, value: Any) -> dict[str, Any]:
    props = {}
    for f in dataclasses.fields(value):
        path = f"{key_path}.{f.name}" if key_path else f.name
        props[f.name] = _field_schema(path, getattr(value, f.name))
    doc = (type(value).__doc__ or "").strip().split("\n\n")[0]
    out: dict[str, Any] = {"type": "object", "additionalProperties": False, "properties": props}
    if doc:
        out["description"] = " ".join(doc.split())
    return out


def params_schema() -> dict[str, Any]:
    """JSON Schema of a parameter file (every section and field, with its paper default and range)."""
    schema = _object_schema("", PAPER_ROBOT)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "aersom-twin parameter file"
    return schema


def _section_types() -> dict[str, type]:
    hints = typing.get_type_hints(RobotParams)
    return {name: hint for name, hint in hints.items()
            if isinstance(hint, type) and not isinstance(hint, types.GenericAlias)}


SECTIONS: tuple[str, ...] = tuple(_section_types())

__all__ = [
    "ParamsFileError",
    "FieldRange",
    "SECTIONS",
    "field_range",
    "load_params",
    "parse_params",
    "robot_from_overrides",
    "robot_from_dict",
    "robot_to_dict",
    "overrides_of",
    "params_schema",
]
