"""The calibration spec: a strict YAML file (``load_spec``) turned into a frozen ``CalibrationSpec``.

::

    calibrate: NAME
    parameters:                     # parameter-file key paths (aersom-twin params --schema), with bounds
      - {key: vehicle.total_mass_kg, min: 7.0, max: 11.0}         # optional `initial` (default: base value)
      - {key: mission.scene.wind.turbulence.intensity_m_s[0], min: 0, max: 3}   # a mission key
    data:
      - {recording: PATH.mcap}      # optional: mission (foreign logs), topic, frame, seed
      - {mission: PATH.yaml, seed: 0}   # no recording: statistics targets with given values only
    targets: pose                   # or: statistics (then a `statistics:` list)
    base_params: FILE.yaml          # optional: the robot the candidates start from (default: the paper's)

Everything is checked here, before anything runs, and a problem is a ``SpecError`` naming the file
and key path: unknown keys, a parameter key the parameter file (or the mission) does not have, a
bound its field does not admit, ``min`` above ``max``, a recording without a pose topic, a foreign
log without its mission. Relative paths are relative to the spec file.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from aersom_twin.mission import LoadedMission, MissionError, load_mission_text
from aersom_twin.params import PAPER_ROBOT, RobotParams
from aersom_twin.params_file import ParamsFileError, load_params, robot_from_overrides
from aersom_twin.recording.poses import PoseTopicError, pose_topic
from aersom_twin.recording.reader import Recording
from aersom_twin.safe_yaml import YamlError, load_yaml

MISSION_PREFIX = "mission."
TARGETS = ("pose", "statistics")
QUANTITIES = {"position": ("x", "y", "z"), "attitude": ("roll", "pitch", "yaw")}
# mean and std of the signed error; mean_abs and std_abs of |e| (the paper's Table_Exp1); max of |e|
STATS = ("mean", "std", "mean_abs", "std_abs", "max")
# residual weights: 1 cm of position and 0.01 rad (0.57 deg) of attitude count alike
DEFAULT_POSITION_SCALE_M = 0.01
DEFAULT_ATTITUDE_SCALE_RAD = 0.01
_MAX_FILE_BYTES = 1 << 20
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*(\[\d+\])?$")


class SpecError(ValueError):
    """A calibration spec that cannot be used: FILE: KEY.PATH: what is wrong."""


@dataclass(frozen=True, kw_only=True)
class Parameter:
    """One calibrated value: ``key`` a parameter-file path (``vehicle.total_mass_kg``, a vector
    element ``vehicle.inertia_B_kgm2[2]``) or a mission path after ``mission.``; bounds inclusive."""

    key: str
    minimum: float
    maximum: float
    initial: float

    @property
    def is_mission(self) -> bool:
        return self.key.startswith(MISSION_PREFIX)


@dataclass(frozen=True, kw_only=True)
class DataItem:
    """One recording (``recording`` None: a mission alone, for statistics targets with given values):
    where its pose comes from and the mission and seed that re-fly it."""

    recording: str | None
    mission_text: str
    mission_source: str
    mission_base_dir: str
    seed: int
    topic: str | None
    frame: str
    own: bool  # a twin recording (its /state and /command rows are read for statistics)


@dataclass(frozen=True, kw_only=True)
class StatTarget:
    """A summary number: ``stat`` (``STATS``) of the ``quantity`` error (``position`` m in I, ``attitude`` rad as
    roll/pitch/yaw of R_d^T R) along ``axis`` over [start_s, end_s]; ``value`` (None: the mean over the
    data's recordings) to be matched within ``tolerance`` (the residual's unit)."""

    name: str
    quantity: str
    axis: str
    stat: str
    start_s: float
    end_s: float
    value: float | None
    tolerance: float


@dataclass(frozen=True, kw_only=True)
class CalibrationSpec:
    name: str
    source: str
    parameters: tuple[Parameter, ...]
    data: tuple[DataItem, ...]
    targets: str
    base: RobotParams
    base_params: str | None
    statistics: tuple[StatTarget, ...] = ()
    seeds: tuple[int, ...] = ()  # statistics: the seeds every candidate flies (common random numbers)
    position_scale_m: float = DEFAULT_POSITION_SCALE_M
    attitude_scale_rad: float = DEFAULT_ATTITUDE_SCALE_RAD
    max_iterations: int = 20
    diff_step: float = 1e-3  # finite-difference step, in units of each parameter's bounds


def _err(source: str, path: str, msg: str) -> SpecError:
    return SpecError(f"{source}: {path}: {msg}" if path else f"{source}: {msg}")


def _keys(source: str, path: str, d: object, allowed: dict[str, bool]) -> dict:
    """``d`` as a mapping with only ``allowed`` keys (value True: required)."""
    if not isinstance(d, dict):
        raise _err(source, path, f"must be a mapping, got {type(d).__name__}")
    for k in d:
        if k not in allowed:
            raise _err(source, f"{path}.{k}" if path else str(k), f"unknown key (allowed: {', '.join(allowed)})")
    for k, required in allowed.items():
        if required and k not in d:
            raise _err(source, f"{path}.{k}" if path else k, "is required")
    return d


def _num(source: str, path: str, v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise _err(source, path, f"must be a finite number, got {v!r}")
    return float(v)


def _split_index(key: str) -> tuple[str, int | None]:
    if key.endswith("]"):
        base, idx = key[:-1].split("[")
        return base, int(idx)
    return key, None


# ---------------------------------------------------------------------------------------------------- values
def _nested(path: list[str], value: object) -> dict:
    out: Any = value
    for name in reversed(path):
        out = {name: out}
    return out


def _get(data: Any, names: list[str]) -> Any:
    for n in names:
        if not isinstance(data, dict) or n not in data:
            return None
        data = data[n]
    return data


def robot_with(base: RobotParams, values: dict[str, float], *, source: str = "parameters") -> RobotParams:
    """``base`` with the parameter-file ``values`` (key path: value) applied, through params_file's checks."""
    robot = base
    for key, value in values.items():
        name, idx = _split_index(key)
        names = name.split(".")
        if idx is not None:
            current = _get_attr(robot, names)
            if not isinstance(current, tuple) or idx >= len(current):
                raise ParamsFileError(f"{source}: {key}: not an element of a vector field")
            value = [*current[:idx], value, *current[idx + 1:]]
        robot = robot_from_overrides(_nested(names, value), source=source, base=robot)
    return robot


def _get_attr(robot: RobotParams, names: list[str]) -> Any:
    obj: Any = robot
    for n in names:
        if not hasattr(obj, n):
            return None
        obj = getattr(obj, n)
    return obj


def base_value(base: RobotParams, key: str) -> float | None:
    """The value at a parameter-file key path in ``base`` (None: no such scalar)."""
    name, idx = _split_index(key)
    v = _get_attr(base, name.split("."))
    if idx is not None:
        v = v[idx] if isinstance(v, tuple) and idx < len(v) else None
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def mission_data(text: str, source: str) -> dict:
    data = load_yaml(text, source=source)
    if not isinstance(data, dict):
        raise SpecError(f"{source}: a mission must be a mapping")
    return data


def set_mission_value(data: dict, key: str, value: float) -> dict:
    """A copy of mission ``data`` with ``key`` (after ``mission.``; ``a.b[i]`` indexes a list) set."""
    out = copy.deepcopy(data)
    name, idx = _split_index(key[len(MISSION_PREFIX):])
    names = name.split(".")
    node = out
    for n in names[:-1]:
        nxt = node.get(n) if isinstance(node, dict) else None
        if nxt is None:
            nxt = node[n] = {}
        if not isinstance(nxt, dict):
            raise KeyError(f"{n} is not a mapping")
        node = nxt
    leaf = names[-1]
    if idx is None:
        node[leaf] = value
    else:
        vec = node.get(leaf)
        if vec is None:
            vec = [0.0, 0.0, 0.0]
        if not isinstance(vec, list) or idx >= len(vec):
            raise KeyError(f"{leaf} has no element {idx}")
        vec = list(vec)
        vec[idx] = value
        node[leaf] = vec
    return out


def mission_value(data: dict, key: str) -> float | None:
    name, idx = _split_index(key[len(MISSION_PREFIX):])
    v = _get(data, name.split("."))
    if idx is not None:
        v = v[idx] if isinstance(v, list) and idx < len(v) else (0.0 if v is None else None)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def loaded_mission(item: DataItem, robot: RobotParams, mission_values: dict[str, float]) -> LoadedMission:
    """The item's mission with the candidate's mission values, for ``robot``."""
    text = item.mission_text
    if mission_values:
        data = mission_data(text, item.mission_source)
        for k, v in mission_values.items():
            data = set_mission_value(data, k, v)
        text = yaml.safe_dump(data, sort_keys=False)
    return load_mission_text(text, item.mission_source, item.mission_base_dir, check_files=False, robot=robot)


# ---------------------------------------------------------------------------------------------------- parsing
def _data_item(source: str, path: str, d: object, spec_dir: Path) -> DataItem:
    d = _keys(source, path, d, {"recording": False, "mission": False, "topic": False, "frame": False, "seed": False})
    if "recording" not in d:
        return _mission_item(source, path, d, spec_dir)
    rec_path = Path(str(d["recording"]))
    rec_path = rec_path if rec_path.is_absolute() else spec_dir / rec_path
    topic = d.get("topic")
    if topic is not None and not isinstance(topic, str):
        raise _err(source, f"{path}.topic", "must be a string")
    frame = d.get("frame", "vehicle")
    if not isinstance(frame, str):
        raise _err(source, f"{path}.frame", "must be a string")
    try:
        topic_used, schema = pose_topic(rec_path, topic)
    except PoseTopicError as exc:
        raise _err(source, f"{path}.recording", str(exc)) from None
    except OSError as exc:
        raise _err(source, f"{path}.recording", f"{rec_path}: cannot read it ({exc.strerror or exc})") from None
    own = schema == "aersom.State"
    rec = Recording.open(rec_path) if (own or "mission" not in d) else None
    if "mission" in d:
        text, mpath = _mission_file(source, path, d["mission"], spec_dir)
        msource, mdir = str(mpath), str(mpath.parent)
    else:
        text = rec.mission_yaml if rec is not None else ""
        if not text:
            raise _err(source, f"{path}.mission", f"{rec_path} has no attached mission.yaml (a foreign log): "
                                                  "give the mission file it flew")
        msource, mdir = f"{rec_path}:mission.yaml", "."
    if "seed" in d:
        seed = _seed(source, f"{path}.seed", d["seed"])
    elif rec is not None and rec.run_info:
        seed = rec.seed
    else:
        seed = _mission_seed(text, msource)
    return DataItem(recording=str(rec_path), mission_text=text, mission_source=msource, mission_base_dir=mdir,
                    seed=seed, topic=topic_used, frame=frame, own=own)


def _seed(source: str, path: str, v: object) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**32:
        raise _err(source, path, f"must be an integer in [0, 4294967295], got {v!r}")
    return int(v)


def _mission_seed(text: str, msource: str) -> int:
    """The seed a mission file names (0 when it names none)."""
    return int(mission_data(text, msource).get("seed", 0) or 0)


def _mission_file(source: str, path: str, value: object, spec_dir: Path) -> tuple[str, Path]:
    """The text of the mission file ``value`` names (relative to the spec's folder) and its path."""
    mpath = Path(str(value))
    mpath = mpath if mpath.is_absolute() else spec_dir / mpath
    try:
        return mpath.read_text(encoding="utf-8"), mpath
    except OSError as exc:
        raise _err(source, f"{path}.mission", f"{mpath}: cannot read it ({exc.strerror or exc})") from None


def _mission_item(source: str, path: str, d: dict, spec_dir: Path) -> DataItem:
    """A data item without a recording: the mission the candidates fly (statistics with given values)."""
    if "mission" not in d:
        raise _err(source, f"{path}.recording", "is required (or give a mission alone, for statistics targets "
                                                "with given values)")
    for k in ("topic", "frame"):
        if k in d:
            raise _err(source, f"{path}.{k}", "only with a recording")
    text, mpath = _mission_file(source, path, d["mission"], spec_dir)
    msource = str(mpath)
    seed = _seed(source, f"{path}.seed", d["seed"]) if "seed" in d else _mission_seed(text, msource)
    return DataItem(recording=None, mission_text=text, mission_source=msource, mission_base_dir=str(mpath.parent),
                    seed=seed, topic=None, frame="vehicle", own=False)


def _parameter(source: str, path: str, d: object, base: RobotParams, mission: dict) -> Parameter:
    d = _keys(source, path, d, {"key": True, "min": True, "max": True, "initial": False})
    key = d["key"]
    if not isinstance(key, str) or not _KEY.match(key):
        raise _err(source, f"{path}.key", f"must be a key path like vehicle.total_mass_kg, got {key!r}")
    lo, hi = _num(source, f"{path}.min", d["min"]), _num(source, f"{path}.max", d["max"])
    if lo >= hi:
        raise _err(source, f"{path}.min", f"{key}: min {lo:g} must be below max {hi:g}")
    if key.startswith(MISSION_PREFIX):
        default = mission_value(mission, key)
        if default is None:
            default = lo
    else:
        default = base_value(base, key)
        if default is None:
            raise _err(source, f"{path}.key", f"{key}: not a numeric field of a parameter file "
                                              "(see aersom-twin params --schema)")
    initial = _num(source, f"{path}.initial", d["initial"]) if "initial" in d else default
    if not lo <= initial <= hi:
        raise _err(source, f"{path}.initial", f"{key}: initial value {initial:g} is outside [{lo:g}, {hi:g}]")
    if not key.startswith(MISSION_PREFIX):
        for bound, name in ((lo, "min"), (hi, "max")):
            try:
                robot_with(base, {key: bound}, source=source)
            except ParamsFileError as exc:
                raise _err(source, f"{path}.{name}", str(exc).split(": ", 1)[-1]) from None
    return Parameter(key=key, minimum=lo, maximum=hi, initial=initial)


def _check_mission_keys(source: str, spec: CalibrationSpec) -> None:
    """Every mission key, at both bounds, must give a valid mission for every recording."""
    for i, p in enumerate(spec.parameters):
        if not p.is_mission:
            continue
        for item in spec.data:
            for bound in (p.minimum, p.maximum):
                try:
                    loaded_mission(item, spec.base, {p.key: bound})
                except (KeyError, MissionError, YamlError) as exc:
                    msg = exc.errors[0] if isinstance(exc, MissionError) else str(exc)
                    raise _err(source, f"parameters[{i}].key", f"{p.key} = {bound:g}: {msg}") from None


def _stat_target(source: str, path: str, d: object, k: int) -> StatTarget:
    d = _keys(source, path, d, {"name": False, "quantity": True, "axis": True, "stat": True, "interval_s": True,
                                "value": False, "tolerance": True})
    q = d["quantity"]
    if q not in QUANTITIES:
        raise _err(source, f"{path}.quantity", f"{q!r} is not allowed (allowed: {', '.join(QUANTITIES)})")
    if d["axis"] not in QUANTITIES[q]:
        allowed = ", ".join(QUANTITIES[q])
        raise _err(source, f"{path}.axis", f"{d['axis']!r} is not allowed for {q} (allowed: {allowed})")
    if d["stat"] not in STATS:
        raise _err(source, f"{path}.stat", f"{d['stat']!r} is not allowed (allowed: {', '.join(STATS)})")
    iv = d["interval_s"]
    if not isinstance(iv, list) or len(iv) != 2:
        raise _err(source, f"{path}.interval_s", "must be [start, end] in seconds")
    a, b = _num(source, f"{path}.interval_s[0]", iv[0]), _num(source, f"{path}.interval_s[1]", iv[1])
    if not 0 <= a < b:
        raise _err(source, f"{path}.interval_s", f"[{a:g}, {b:g}] must have 0 <= start < end")
    tol = _num(source, f"{path}.tolerance", d["tolerance"])
    if tol <= 0:
        raise _err(source, f"{path}.tolerance", f"must be positive, got {tol:g}")
    value = _num(source, f"{path}.value", d["value"]) if "value" in d else None
    name = d.get("name", f"{q}_{d['axis']}_{d['stat']}_{k}")
    return StatTarget(name=str(name), quantity=q, axis=d["axis"], stat=d["stat"], start_s=a, end_s=b, value=value,
                      tolerance=tol)


def parse_spec(data: object, source: str, spec_dir: Path, *, base: RobotParams | None = None,
               base_label: str | None = None) -> CalibrationSpec:
    """The spec of ``data`` (a parsed YAML mapping). ``base``: the robot the candidates start from when
    the spec names no ``base_params`` (default: the paper's), ``base_label`` where it came from, in words
    (a caller's robot in memory, e.g. the dashboard's active one)."""
    d = _keys(source, "", data, {"calibrate": True, "parameters": True, "data": True, "targets": True,
                                 "statistics": False, "seeds": False, "base_params": False, "position_scale_m": False,
                                 "attitude_scale_rad": False, "max_iterations": False, "diff_step": False})
    name = d["calibrate"]
    if not isinstance(name, str) or not re.match(r"^[A-Za-z0-9_.-]{1,80}$", name):
        raise _err(source, "calibrate", f"must be a file-name safe name, got {name!r}")
    if d["targets"] not in TARGETS:
        raise _err(source, "targets", f"{d['targets']!r} is not allowed (allowed: {', '.join(TARGETS)})")
    base, base_path = (PAPER_ROBOT, None) if base is None else (base, base_label)
    if "base_params" in d:
        bp = Path(str(d["base_params"]))
        bp = bp if bp.is_absolute() else spec_dir / bp
        try:
            base = load_params(bp)
        except ParamsFileError as exc:
            raise _err(source, "base_params", str(exc)) from None
        base_path = str(bp)
    data_list = d["data"]
    if not isinstance(data_list, list) or not data_list:
        raise _err(source, "data", "must be a non-empty list of {recording: PATH.mcap}")
    items = tuple(_data_item(source, f"data[{i}]", x, spec_dir) for i, x in enumerate(data_list))
    plist = d["parameters"]
    if not isinstance(plist, list) or not plist:
        raise _err(source, "parameters", "must be a non-empty list of {key, min, max}")
    first_mission = mission_data(items[0].mission_text, items[0].mission_source)
    params = tuple(_parameter(source, f"parameters[{i}]", x, base, first_mission) for i, x in enumerate(plist))
    keys = [p.key for p in params]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise _err(source, "parameters", f"{dup[0]} is listed twice")
    extra: dict[str, Any] = {}
    for k in ("position_scale_m", "attitude_scale_rad", "diff_step"):
        if k in d:
            v = _num(source, k, d[k])
            if v <= 0 or (k == "diff_step" and v > 0.1):
                raise _err(source, k, f"{v:g} must be positive{' and at most 0.1' if k == 'diff_step' else ''}")
            extra[k] = v
    if "max_iterations" in d:
        v = d["max_iterations"]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 1000:
            raise _err(source, "max_iterations", f"must be an integer in [1, 1000], got {v!r}")
        extra["max_iterations"] = v
    stats: tuple[StatTarget, ...] = ()
    seeds: tuple[int, ...] = ()
    if d["targets"] == "pose":
        for i, it in enumerate(items):
            if it.recording is None:
                raise _err(source, f"data[{i}].recording", "targets: pose needs a recording to compare with")
    if d["targets"] == "statistics":
        sl = d.get("statistics")
        if not isinstance(sl, list) or not sl:
            raise _err(source, "statistics", "targets: statistics needs a non-empty list of statistics")
        stats = tuple(_stat_target(source, f"statistics[{i}]", x, i) for i, x in enumerate(sl))
        for i, s in enumerate(stats):
            if s.value is None and not all(it.own for it in items):
                what = "a mission without a recording has no data" if any(it.recording is None for it in items) \
                    else "a foreign log has no reference to measure errors against"
                raise _err(source, f"statistics[{i}].value", f"{what}: give the target value")
        sv = d.get("seeds", [it.seed for it in items])
        if (not isinstance(sv, list) or not sv
                or not all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**32 for s in sv)):
            raise _err(source, "seeds", "must be a non-empty list of integers in [0, 4294967295]")
        seeds = tuple(int(s) for s in sv)
    elif "statistics" in d or "seeds" in d:
        raise _err(source, "statistics" if "statistics" in d else "seeds", "only with targets: statistics")
    spec = CalibrationSpec(name=name, source=source, parameters=params, data=items, targets=d["targets"], base=base,
                           base_params=base_path, statistics=stats, seeds=seeds, **extra)
    for i, item in enumerate(items):
        try:
            loaded_mission(item, base, {})
        except (MissionError, YamlError) as exc:
            msg = exc.errors[0] if isinstance(exc, MissionError) else str(exc)
            raise _err(source, f"data[{i}].mission", msg) from None
    _check_mission_keys(source, spec)
    return spec


def load_spec(path: str | Path) -> CalibrationSpec:
    p = Path(path)
    try:
        if p.stat().st_size > _MAX_FILE_BYTES:
            raise SpecError(f"{p}: over the {_MAX_FILE_BYTES} byte limit of a calibration spec")
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(f"{p}: no such calibration spec") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{p}: cannot read it ({exc})") from None
    try:
        data = load_yaml(text, source=str(p))
    except YamlError as exc:
        raise SpecError(str(exc)) from None
    return parse_spec(data, str(p), p.resolve().parent)


__all__ = ["CalibrationSpec", "DataItem", "Parameter", "SpecError", "StatTarget", "load_spec", "loaded_mission",
           "parse_spec", "robot_with"]
