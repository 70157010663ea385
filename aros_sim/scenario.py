"""Scenario files: objects, obstacles and the movements ARoS makes, as validated TOML.

A scenario is a TOML file::

    name = "my_scene"                    # optional; default: the file's stem

    [settings]                           # all optional; defaults reproduce the paper
    duration_s = 2.0                     # movement duration T [s]
    tb = 0.5                             # normalised bounce time
    n_t = 10                             # trajectory points of Pb (N_T)
    solver = "ours"                      # "ours" or "paper"
    settle_s = 0.4                       # settling time after each movement [s]
    bounce = true                        # false: direct movements only (fault injection)
    squeeze_deg = 9.0                    # grip squeeze past the contact angle [deg]
    grasp_choice = true                  # false: the first feasible grasp, no regrasp
    coordination = true                  # false: arms moving at once planned apart (a fault)

    [[objects]]
    name = "wheel1"
    kind = "wheel"                       # wheel | nut | column | box | cylinder | sphere
    pos = [-0.505, -0.495, 0.92]         # [m], world frame
    euler_deg = [0, 0, 0]                # xyz Euler angles [deg]
    size = [0.05, 0.05, 0.05]            # full extents, primitives only [m]
    mass = 0.2                           # primitives only [kg]
    held_by_human = false                # true: the human partner's hand holds it

    [[obstacles]]                        # static primitives
    name = "crate"
    kind = "box"                         # box | cylinder | sphere
    pos = [-0.5, 0.3, 1.0]
    size = [0.1, 0.1, 0.2]

    [[movements]]
    type = "reach_to_grasp"              # request | reach_to_grasp | transport | return_home
                                         # | reach (the palm to pos, optional euler_deg)
                                         # | handover (arm gives object to the other arm)
    # to = "left"                        # handover: the receiving arm (default: the other)
    arm = "right"                        # right | left | auto (grasps, transports, returns)
    object = "wheel2"                    # reach_to_grasp, transport
    grip = "precision"                   # precision | full; omitted: the planner chooses
    slot = "wheel2_slot"                 # transport: a slot site, or pos (+ euler_deg)
    # pos = [-0.45, 0.25, 1.25]          # request: where the partner hands the object over
    panels = ["G grasp nut"]             # optional snapshot letters and captions
    name = "grasp_nut"                   # optional; default "<type>_<object or arm>"
    # with = "insert_wheel"              # start together with the movement just before
                                         # (the other arm's): both arms move at once

Unknown keys, wrong types, NaN or infinite numbers and references to things that do not
exist are rejected with a :class:`~aros_sim.errors.ScenarioError` naming the field.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from aros_sim import names
from aros_sim.errors import ScenarioError
from aros_sim.objects import OBJECT_KINDS, PRIMITIVE_KINDS

MOVEMENT_TYPES = ("request", "reach_to_grasp", "transport", "return_home", "reach", "handover")
GRIPS = ("precision", "full")
AUTO = "auto"  # a movement's arm: the planner chooses (the cheapest grasp and placement)
SOLVERS = ("ours", "paper")
CONCURRENT_TYPES = ("request", "reach_to_grasp", "transport", "return_home", "reach")


@dataclass(frozen=True)
class Settings:
    """Run settings; the defaults reproduce the paper's constants (T scaled to seconds)."""

    duration_s: float = 2.0
    tb: float = 0.5
    n_t: int = 10
    solver: str = "ours"
    settle_s: float = 0.4
    bounce: bool = True
    squeeze_deg: float = 9.0
    # false: a grasp takes the first feasible candidate, with no placement in view and no
    # regrasp (fault injection, and the paper's fixed grips)
    grasp_choice: bool = True
    # false: of two movements run together, the second is planned as if alone (the other arm
    # where it stands); the two-arm check still runs (fault injection)
    coordination: bool = True


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    kind: str
    pos: tuple[float, float, float]
    euler_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size: tuple[float, ...] | None = None
    mass: float | None = None
    held_by_human: bool = False


@dataclass(frozen=True)
class ObstacleSpec:
    name: str
    kind: str
    pos: tuple[float, float, float]
    size: tuple[float, ...]
    euler_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class MovementSpec:
    type: str
    arm: str = "right"
    object: str | None = None
    grip: str | None = None  # None: the planner chooses the grip type too
    slot: str | None = None
    pos: tuple[float, float, float] | None = None
    euler_deg: tuple[float, float, float] | None = None
    name: str = ""
    panels: tuple[str, ...] = ()
    duration_s: float | None = None  # this movement's T; None: the settings' duration_s
    squeeze_deg: float | None = None  # this grasp's squeeze; None: the settings' squeeze_deg
    # ``with`` in the file: the name of the movement just before, of the other arm, that this
    # one starts together with (both arms move at once); None: after everything before it
    with_: str | None = None
    to: str | None = None  # a handover's receiving arm (None: the other arm)


@dataclass(frozen=True)
class Scenario:
    name: str
    settings: Settings = field(default_factory=Settings)
    objects: tuple[ObjectSpec, ...] = ()
    obstacles: tuple[ObstacleSpec, ...] = ()
    movements: tuple[MovementSpec, ...] = ()

    def object(self, name: str) -> ObjectSpec:
        for o in self.objects:
            if o.name == name:
                return o
        raise ScenarioError(f"object '{name}' is not in the scenario; objects: "
                            f"{', '.join(o.name for o in self.objects) or '(none)'}")

    def with_settings(self, **changes: Any) -> Scenario:
        return replace(self, settings=replace(self.settings, **changes))


# ------------------------------------------------------------------------------- validation


def _check_keys(table: dict, allowed: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {', '.join(unknown)}; "
                            f"allowed: {', '.join(allowed)}")


def _number(value: Any, where: str, *, positive: bool = False, minimum: float | None = None,
            maximum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{where} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ScenarioError(f"{where} must be finite, got {value!r}")
    if positive and v <= 0:
        raise ScenarioError(f"{where} must be > 0, got {value!r}")
    if minimum is not None and v < minimum or maximum is not None and v > maximum:
        raise ScenarioError(f"{where} must be in [{minimum}, {maximum}], got {value!r}")
    return v


def _vector(value: Any, n: int | None, where: str, positive: bool = False) -> tuple[float, ...]:
    if not isinstance(value, list) or (n is not None and len(value) != n) or not value:
        size = f"{n} numbers" if n else "a list of numbers"
        raise ScenarioError(f"{where} must be {size}, got {value!r}")
    return tuple(_number(v, f"{where}[{i}]", positive=positive) for i, v in enumerate(value))


def _choice(value: Any, allowed: tuple[str, ...], where: str) -> str:
    if value not in allowed:
        raise ScenarioError(f"{where} = {value!r} is not allowed; allowed: {', '.join(allowed)}")
    return value


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ScenarioError(f"{where} must be a non-empty string, got {value!r}")
    if not all(c.isalnum() or c in "_-" for c in value):
        raise ScenarioError(f"{where} = {value!r} may hold only letters, digits, '_' and '-'")
    return value


def _bool(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise ScenarioError(f"{where} must be true or false, got {value!r}")
    return value


def _settings(table: Any) -> Settings:
    if not isinstance(table, dict):
        raise ScenarioError("[settings] must be a table")
    allowed = tuple(Settings.__dataclass_fields__)
    _check_keys(table, allowed, "[settings]")
    out: dict[str, Any] = {}
    for key, value in table.items():
        where = f"settings.{key}"
        if key == "solver":
            out[key] = _choice(value, SOLVERS, where)
        elif key in ("bounce", "grasp_choice", "coordination"):
            out[key] = _bool(value, where)
        elif key == "n_t":
            if isinstance(value, bool) or not isinstance(value, int) or not 2 <= value <= 100:
                raise ScenarioError(f"{where} must be an integer in [2, 100], got {value!r}")
            out[key] = value
        elif key == "tb":
            v = _number(value, where)
            if not 0 < v < 1:
                raise ScenarioError(f"{where} must be in (0, 1), got {value!r}")
            out[key] = v
        elif key == "duration_s":
            out[key] = _number(value, where, positive=True, maximum=60.0)
        else:
            out[key] = _number(value, where, minimum=0.0, maximum=60.0)
    return Settings(**out)


def _object(table: Any, i: int) -> ObjectSpec:
    where = f"objects[{i}]"
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table")
    _check_keys(table, tuple(ObjectSpec.__dataclass_fields__), where)
    for key in ("name", "kind", "pos"):
        if key not in table:
            raise ScenarioError(f"{where}.{key} is missing")
    kind = _choice(table["kind"], OBJECT_KINDS, f"{where}.kind")
    size = table.get("size")
    if kind in PRIMITIVE_KINDS:
        if size is None:
            raise ScenarioError(f"{where}.size is missing (full extents of the {kind} in m)")
        n = {"box": 3, "cylinder": 2, "sphere": 1}[kind]
        size = _vector(size, n, f"{where}.size", positive=True)
    elif size is not None:
        raise ScenarioError(f"{where}.size is only for {', '.join(PRIMITIVE_KINDS)}; "
                            f"a {kind} has fixed dimensions")
    mass = table.get("mass")
    if mass is not None:
        mass = _number(mass, f"{where}.mass", positive=True, maximum=5.0)
    return ObjectSpec(
        name=_string(table["name"], f"{where}.name"),
        kind=kind,
        pos=_vector(table["pos"], 3, f"{where}.pos"),
        euler_deg=_vector(table.get("euler_deg", [0, 0, 0]), 3, f"{where}.euler_deg"),
        size=size,
        mass=mass,
        held_by_human=_bool(table.get("held_by_human", False), f"{where}.held_by_human"),
    )


def _obstacle(table: Any, i: int) -> ObstacleSpec:
    where = f"obstacles[{i}]"
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table")
    _check_keys(table, tuple(ObstacleSpec.__dataclass_fields__), where)
    for key in ("name", "kind", "pos", "size"):
        if key not in table:
            raise ScenarioError(f"{where}.{key} is missing")
    kind = _choice(table["kind"], PRIMITIVE_KINDS, f"{where}.kind")
    n = {"box": 3, "cylinder": 2, "sphere": 1}[kind]
    return ObstacleSpec(
        name=_string(table["name"], f"{where}.name"),
        kind=kind,
        pos=_vector(table["pos"], 3, f"{where}.pos"),
        size=_vector(table["size"], n, f"{where}.size", positive=True),
        euler_deg=_vector(table.get("euler_deg", [0, 0, 0]), 3, f"{where}.euler_deg"),
    )


def _movement(table: Any, i: int) -> MovementSpec:
    where = f"movements[{i}]"
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table")
    _check_keys(table, (*(k for k in MovementSpec.__dataclass_fields__ if k != "with_"), "with"),
                where)
    if "type" not in table:
        raise ScenarioError(f"{where}.type is missing; allowed: {', '.join(MOVEMENT_TYPES)}")
    mtype = _choice(table["type"], MOVEMENT_TYPES, f"{where}.type")
    arms = (*names.SIDES, AUTO) if mtype in ("reach_to_grasp", "transport", "return_home",
                                             "handover") else names.SIDES
    arm = _choice(table.get("arm", "right"), arms, f"{where}.arm")
    obj = table.get("object")
    if mtype in ("reach_to_grasp", "transport", "handover") and obj is None:
        raise ScenarioError(f"{where}.object is missing (a {mtype} needs the object's name)")
    if obj is not None:
        obj = _string(obj, f"{where}.object")
    slot, pos, euler = table.get("slot"), table.get("pos"), table.get("euler_deg")
    if mtype == "transport":
        if (slot is None) == (pos is None):
            raise ScenarioError(f"{where}: a transport needs exactly one of slot or pos")
        if slot is not None:
            slot = _choice(slot, names.SLOTS, f"{where}.slot")
        else:
            pos = _vector(pos, 3, f"{where}.pos")
            euler = _vector(euler if euler is not None else [0, 0, 0], 3, f"{where}.euler_deg")
    elif mtype == "reach":
        if pos is None or slot is not None:
            raise ScenarioError(f"{where}: a reach needs pos (where the palm centre goes, "
                                f"[m]) and no slot; euler_deg (the palm's orientation) is "
                                f"optional")
        pos = _vector(pos, 3, f"{where}.pos")
        euler = None if euler is None else _vector(euler, 3, f"{where}.euler_deg")
    elif mtype == "handover" and slot is None and euler is None:
        if pos is not None:  # where the object's centre meets the receiving hand
            pos = _vector(pos, 3, f"{where}.pos")
    elif mtype == "request" and slot is None and pos is not None and euler is None:
        pos = _vector(pos, 3, f"{where}.pos")  # the hand-over place of the object's centre
    elif slot is not None or pos is not None or euler is not None:
        raise ScenarioError(f"{where}: slot is only for transport movements, euler_deg for "
                            f"transport and reach, pos for transport (the placement), reach "
                            f"(the palm's place), request (the hand-over place) and handover "
                            f"(where the hands meet)")
    panels = table.get("panels", [])
    if not isinstance(panels, list) or not all(isinstance(p, str) and p.strip() for p in panels):
        raise ScenarioError(f"{where}.panels must be a list of strings like \"A request\"")
    name = table.get("name", "")
    if not isinstance(name, str):
        raise ScenarioError(f"{where}.name must be a string")
    duration = table.get("duration_s")
    if duration is not None:
        duration = _number(duration, f"{where}.duration_s", positive=True)
    squeeze = table.get("squeeze_deg")
    if squeeze is not None:
        if mtype not in ("reach_to_grasp", "handover"):
            raise ScenarioError(f"{where}.squeeze_deg is only for reach_to_grasp and handover "
                                f"movements (the grasping hand's squeeze)")
        squeeze = _number(squeeze, f"{where}.squeeze_deg", minimum=0.0, maximum=45.0)
    to = table.get("to")
    if to is not None:
        if mtype != "handover":
            raise ScenarioError(f"{where}.to is only for handover movements (the arm that "
                                f"takes the object)")
        to = _choice(to, names.SIDES, f"{where}.to")
        if to == arm:
            raise ScenarioError(f"{where}.to = '{to}': a handover passes the object to the "
                                f"other arm; arm is '{arm}'")
    together = table.get("with")
    if together is not None:
        if not isinstance(together, str) or not together.strip():  # any movement's name
            raise ScenarioError(f"{where}.with must be a movement's name, got {together!r}")
        if mtype == "handover":
            raise ScenarioError(f"{where}.with: a handover runs alone (it uses both arms); "
                                f"with is for {', '.join(CONCURRENT_TYPES)}")
    return MovementSpec(
        type=mtype, arm=arm, object=obj,
        grip=None if table.get("grip") is None else _choice(table["grip"], GRIPS,
                                                             f"{where}.grip"),
        slot=slot, pos=pos, euler_deg=euler, name=name or f"{mtype}_{obj or arm}",
        panels=tuple(panels), duration_s=duration, squeeze_deg=squeeze, with_=together, to=to,
    )


def _pairs(movements: tuple[MovementSpec, ...]) -> tuple[MovementSpec, ...]:
    """Check every ``with`` (it names the movement just before, of the other arm, which is in
    no other pair) and give an ``auto`` arm in a pair the other arm."""
    out = list(movements)
    partnered: set[int] = set()
    for i, mv in enumerate(movements):
        if mv.with_ is None:
            continue
        where = f"movements[{i}].with"
        named = [k for k, m in enumerate(movements) if m.name == mv.with_]
        if not named:
            raise ScenarioError(f"{where} = '{mv.with_}' is not the name of a movement; names: "
                                f"{', '.join(m.name for m in movements[:i]) or '(none)'}")
        if len(named) > 1:
            raise ScenarioError(f"{where} = '{mv.with_}' names {len(named)} movements; give "
                                f"them distinct names")
        k = named[0]
        if k != i - 1:
            raise ScenarioError(f"{where} = '{mv.with_}': a movement starts together with the "
                                f"movement just before it, and '{mv.with_}' is movements[{k}]")
        other = out[k]
        if other.with_ is not None or k in partnered:
            raise ScenarioError(f"{where} = '{mv.with_}': that movement already moves together "
                                f"with another (two arms, two movements at once)")
        if other.type == "handover":
            raise ScenarioError(f"{where} = '{mv.with_}': a handover runs alone (it uses both "
                                f"arms)")
        if other.type == "request" and mv.type == "request":
            raise ScenarioError(f"{where} = '{mv.with_}': two requests cannot run at once (the "
                                f"partner serves one arm at a time)")
        if other.arm == AUTO:
            raise ScenarioError(f"movements[{k}].arm: a movement another starts with needs its "
                                f"arm named ({', '.join(names.SIDES)}), not {AUTO}")
        if mv.object is not None and mv.object == other.object:
            raise ScenarioError(f"{where} = '{mv.with_}': both movements handle "
                                f"'{mv.object}'; two arms at once handle two objects")
        arm = mv.arm
        if arm == AUTO:
            arm = names.SIDES[1 - names.SIDES.index(other.arm)]
            out[i] = replace(mv, arm=arm)
        if arm == other.arm:
            raise ScenarioError(f"{where} = '{mv.with_}': both movements use the {arm} arm; a "
                                f"movement moves together with one of the other arm")
        partnered.add(k)
    return tuple(out)


def parse_scenario(data: dict, name: str) -> Scenario:
    """Validate a scenario given as the parsed TOML table."""
    _check_keys(data, ("name", "settings", "objects", "obstacles", "movements"), "scenario")
    name = _string(data.get("name", name), "name")
    settings = _settings(data.get("settings", {}))
    lists = {}
    for key in ("objects", "obstacles", "movements"):
        value = data.get(key, [])
        if not isinstance(value, list):
            raise ScenarioError(f"{key} must be an array of tables ([[{key}]])")
        lists[key] = value
    objects = tuple(_object(t, i) for i, t in enumerate(lists["objects"]))
    obstacles = tuple(_obstacle(t, i) for i, t in enumerate(lists["obstacles"]))
    movements = tuple(_movement(t, i) for i, t in enumerate(lists["movements"]))
    if not movements:
        raise ScenarioError("movements: a scenario needs at least one [[movements]] entry")
    movements = _pairs(movements)
    seen: set[str] = set()
    for kind, items in (("objects", objects), ("obstacles", obstacles)):
        for item in items:
            if item.name in seen:
                raise ScenarioError(f"{kind}: the name '{item.name}' is used twice")
            seen.add(item.name)
    known = {o.name for o in objects}
    for i, mv in enumerate(movements):
        if mv.object is not None and mv.object not in known:
            raise ScenarioError(f"movements[{i}].object = '{mv.object}' is not an object of the "
                                f"scenario; objects: {', '.join(sorted(known)) or '(none)'}")
    if sum(o.held_by_human for o in objects) > 1:
        raise ScenarioError("objects: the human partner can hold only one object")
    return Scenario(name, settings, objects, obstacles, movements)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file '{path}' does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"scenario file '{path}' is not valid TOML: {exc}") from None
    return parse_scenario(data, path.stem)


DEFAULT_DEMO = "toy_vehicle"


def embedded_names() -> dict[str, str]:
    """The embedded scenarios (``aros demo NAME``): name -> the first line of its header."""
    out = {}
    for entry in sorted(resources.files("aros_sim.scenarios").iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            first = entry.read_text("utf-8").splitlines()[0] if entry.is_file() else ""
            out[entry.name[:-len(".toml")]] = first.lstrip("# ").rstrip(":")
    return out


def embedded_scenario(name: str = DEFAULT_DEMO) -> Scenario:
    """An embedded scenario by name (see :func:`embedded_names`)."""
    known = embedded_names()
    if name not in known:
        raise ScenarioError(f"demo '{name}' is not an embedded scenario; allowed: "
                            f"{', '.join(known)}")
    text = resources.files("aros_sim.scenarios").joinpath(f"{name}.toml").read_text("utf-8")
    return parse_scenario(tomllib.loads(text), name)


def default_scenario() -> Scenario:
    """The embedded toy-vehicle sequence (the paper's Figure 1, panels A-L)."""
    return embedded_scenario(DEFAULT_DEMO)
