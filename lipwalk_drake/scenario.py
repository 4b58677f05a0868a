"""Scenario schema: one typed object that drives the CLI, notebooks, tests and sweeps.

A scenario is a YAML file in ``diagrams/`` loaded with ``pydrake.common.yaml.yaml_load_typed``
into :class:`Scenario`. Command-line overrides ``--set dotted.key=value`` go through the same
typed loader. Every value the paper leaves open is a field with a default and its reason.
"""

import dataclasses as dc
import difflib
import math
import types
import typing
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load_data, yaml_load_typed

from lipwalk_drake.control_config import (
    ControllerConfig,
    PlannerConfig,
    SwingConfig,
    WalkingConfig,
    check_configs,
    energy_bound,
    walking_config,
)
from lipwalk_drake.resources import data_dir

__all__ = [
    "ContactConfig",
    "ControllerConfig",
    "FallConfig",
    "InitialState",
    "OutputConfig",
    "PlannerConfig",
    "PlantConfig",
    "Push",
    "Scenario",
    "ScenarioError",
    "SpeedCommand",
    "SwingConfig",
    "add_override_argument",
    "apply_overrides",
    "dump_scenario",
    "load_scenario",
    "walking_config_of",
]

DIAGRAMS_DIR = data_dir("diagrams")
DEFAULT_SCENARIO = DIAGRAMS_DIR / "paper_edes05.yaml"


class ScenarioError(ValueError):
    """A scenario that cannot be run: names the field, its value and the limit."""


@dc.dataclass
class PlantConfig:
    """The discrete MultibodyPlant."""

    # Time step [s]. 1 ms: the paper's 1 kHz control rate, and stable for 2e5 N/m point contact
    # on a 39 kg robot (contact period 2*pi*sqrt(39/2e5) = 88 ms >> 1 ms).
    time_step: float = 0.001
    # "sap" (convex, exact Coulomb cone; default) or "similar"/"lagged" (Drake's other convex
    # approximations). TAMSI is deprecated and not offered. "lagged" uses the previous normal
    # force in the friction cone, so |Ft|/Fn can exceed mu at touchdown.
    discrete_contact_approximation: str = "sap"
    # "point" or "hydroelastic" (hydroelastic_with_fallback is accepted too).
    contact_model: str = "point"


@dc.dataclass
class ContactConfig:
    """Foot-ground contact; applied to the feet and the ground alike."""

    # Coulomb friction mu (static = dynamic) of the floor [-]. 0.4: the paper's cases (a dry
    # rubber-on-concrete floor is 0.6-0.8). Any mu > 0 is a valid floor: the plan counts on
    # min(mu, planner.mu_design), so more friction leaves the gait as it is and adds margin.
    mu: float = 0.4
    # Effective foot-ground point-contact stiffness [N/m] (each side gets 2x, as Drake combines
    # the two in series). 2e5: the robot's weight (382 N) sinks a foot ~2 mm.
    point_stiffness: float = 2.0e5
    # Hunt-Crossley dissipation [s/m] used by "similar"/"lagged". 5 s/m gives
    # a nearly plastic touchdown at walking speeds (0.1-0.5 m/s), so the foot does not bounce.
    hunt_crossley_dissipation: float = 5.0
    # SAP's linear dissipation time scale [s]: on the order of the time step, a damped contact.
    relaxation_time: float = 0.002
    # Hydroelastic modulus of the compliant foot spheres [Pa]. 5e7 Pa: with a 1 cm sphere the
    # weight then sinks the foot ~1-2 mm; 5e6 Pa is too soft.
    hydroelastic_modulus: float = 5.0e7
    # Hydroelastic mesh resolution hint for the foot spheres [m]: half the radius.
    resolution_hint: float = 0.005


@dc.dataclass
class Push:
    """A constant force applied at the torso COM, in world x and z [N], over [start, start+dur]."""

    force_x: float = 100.0
    force_z: float = 0.0
    start: float = 2.5  # [s]
    duration: float = 0.1  # [s]


@dc.dataclass
class InitialState:
    """Initial plant state. Empty lists mean Table 2 (right leg in stance, at rest)."""

    q: list[float] = dc.field(default_factory=list)  # 7 plant positions, see model.py
    v: list[float] = dc.field(default_factory=list)  # 7 plant velocities


@dc.dataclass
class FallConfig:
    """When a run counts as a fall (and stops early)."""

    # Hip height over the lower foot point below which the robot has fallen [m] (issue target).
    min_hip_height: float = 0.6
    # Torso pitch beyond which the robot has fallen [rad] (~46 deg).
    max_pitch: float = 0.8
    # Stop the simulation at the first fall.
    stop_on_fall: bool = True


@dc.dataclass
class OutputConfig:
    """What a run records."""

    # Record a Meshcat animation and export replay.html.
    meshcat: bool = True
    # Meshcat TCP port on localhost; 0 = the first free one of 7000-7099. A busy port falls
    # back to a free one with a warning.
    meshcat_port: int = 0
    # Replay frame rate [1/s]: 32 fps gives ~2.4 MB for 8 s.
    replay_fps: float = 32.0
    # Log period [s]: 1 kHz, the control rate.
    log_period: float = 0.001


@dc.dataclass
class SpeedCommand:
    """From time ``t`` [s] on, the planner's desired orbit energy is ``e_des`` [J/kg]."""

    t: float = 0.0
    e_des: float = 0.5


@dc.dataclass
class Scenario:
    """One simulation: model, contact, pushes, controller, duration and outputs."""

    name: str = "scenario"
    description: str = ""
    # Simulated duration [s]; the paper shows 8 s.
    duration: float = 8.0
    plant: PlantConfig = dc.field(default_factory=PlantConfig)
    contact: ContactConfig = dc.field(default_factory=ContactConfig)
    pushes: list[Push] = dc.field(default_factory=list)
    initial: InitialState = dc.field(default_factory=InitialState)
    planner: PlannerConfig = dc.field(default_factory=PlannerConfig)
    swing: SwingConfig = dc.field(default_factory=SwingConfig)
    controller: ControllerConfig = dc.field(default_factory=ControllerConfig)
    fall: FallConfig = dc.field(default_factory=FallConfig)
    output: OutputConfig = dc.field(default_factory=OutputConfig)
    # Speed commands: each {t, e_des} sets the planner's desired orbit energy from time t [s]
    # on (through its desired_orbit_energy input port); planner.e_des applies before the first.
    speed_commands: list[SpeedCommand] = dc.field(default_factory=list)


def _resolve_annotations(*classes: type) -> None:
    """Drake's typed YAML loader reads ``dataclasses.Field.type``; resolve string annotations
    (``from __future__ import annotations``) to real types once, at import."""
    for cls in classes:
        hints = typing.get_type_hints(cls)
        for f in dc.fields(cls):
            f.type = hints[f.name]


_resolve_annotations(
    PlannerConfig,
    SwingConfig,
    ControllerConfig,
    PlantConfig,
    ContactConfig,
    Push,
    InitialState,
    FallConfig,
    OutputConfig,
    SpeedCommand,
    Scenario,
)


def _wrap_yaml_error(err: Exception, where: str) -> ScenarioError:
    return ScenarioError(f"{where}: {err}")


# --- the schema walk: unknown keys and wrong shapes named by their dotted path -------------------


def _field_types(cls: type) -> dict[str, object]:
    """Field name -> type of a dataclass (string annotations resolved)."""
    try:
        hints = typing.get_type_hints(cls)
    except Exception:  # an annotation that does not resolve: use what the field holds
        hints = {}
    return {f.name: hints.get(f.name, f.type) for f in dc.fields(cls)}


def _type_name(typ: object, plural: bool = False) -> str:
    """A reader's name of a schema type: "float", "a list of floats", "a Push mapping"."""
    if dc.is_dataclass(typ):
        return f"{typ.__name__} mappings" if plural else f"a {typ.__name__} mapping"
    origin, args = typing.get_origin(typ), typing.get_args(typ)
    if origin in (list, tuple) and args:
        return f"a list of {_type_name(args[0], plural=True)}"
    if origin is dict and len(args) == 2:
        return f"a mapping to {_type_name(args[1], plural=True)}"
    name = getattr(typ, "__name__", str(typ))
    return f"{name}s" if plural else name


def _unknown_field(where: str, key: object, names: list[str]) -> str:
    """The message for a key the schema does not have, with the nearest field if any."""
    parent, _, _ = where.rpartition(".")
    if "[" in str(key):
        return (
            f"{where} is not a scenario field: a list is set whole, e.g. "
            "--set 'pushes=[{force_x: 50, start: 1.0}]'"
        )
    close = difflib.get_close_matches(str(key), names, n=1, cutoff=0.6)
    if close:
        nearest = f"{parent}.{close[0]}" if parent else close[0]
        return f"{where} is not a scenario field (did you mean {nearest}?)"
    return f"{where} is not a scenario field ({parent or 'a scenario'} has: {', '.join(names)})"


def check_schema(data: object, schema: type | None = None, path: str = "") -> None:
    """Check YAML data (plain dicts and lists) against a dataclass schema before Drake loads it.

    Walks the dataclasses' fields generically (nested dataclasses, ``list[T]``, ``dict[str, T]``,
    ``T | None``), so new fields need no change here.

    Raises:
        ScenarioError: for the first key the schema does not have, naming its dotted path
            (``planner.e_dez``) and the nearest field (difflib), or for a value whose shape
            cannot be the field's (a scalar where a mapping or list belongs, a word where a
            number belongs).
    """
    schema = Scenario if schema is None else schema
    what = path or "the scenario"
    if dc.is_dataclass(schema):
        if data is None:
            return
        if not isinstance(data, dict):
            raise ScenarioError(
                f"{what} = {data!r} has the wrong type: expected {_type_name(schema)}"
            )
        fields = _field_types(schema)
        for key, value in data.items():
            where = f"{path}.{key}" if path else str(key)
            if key not in fields:
                raise ScenarioError(_unknown_field(where, key, list(fields)))
            check_schema(value, fields[key], where)
        return
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if origin in (typing.Union, types.UnionType):
        arms = [a for a in args if a is not type(None)]
        if data is not None and len(arms) == 1:
            check_schema(data, arms[0], path)
        return
    if origin in (list, tuple):
        if not isinstance(data, list):
            raise ScenarioError(
                f"{what} = {data!r} has the wrong type: expected {_type_name(schema)}"
            )
        if args:
            for i, item in enumerate(data):
                check_schema(item, args[0], f"{path}[{i}]")
        return
    if origin is dict:
        if not isinstance(data, dict):
            raise ScenarioError(
                f"{what} = {data!r} has the wrong type: expected {_type_name(schema)}"
            )
        if len(args) == 2:
            for key, value in data.items():
                check_schema(value, args[1], f"{path}[{key!r}]")
        return
    if schema in (float, int):
        bad = isinstance(data, (dict, list, bool))
        if schema is int and isinstance(data, float) and not data.is_integer():
            bad = True
        if isinstance(data, str):
            try:
                schema(data)
            except ValueError:
                bad = True
        if bad:
            raise ScenarioError(f"{what} = {data!r} has the wrong type: expected {schema.__name__}")
    elif schema in (str, bool) and data is not None and not isinstance(data, schema):
        raise ScenarioError(f"{what} = {data!r} has the wrong type: expected {schema.__name__}")


def load_scenario(path: str | Path | None = None, overrides: list[str] | None = None) -> Scenario:
    """Load a scenario YAML file (default ``diagrams/paper_edes05.yaml``), apply ``--set``
    overrides, and validate it.

    Raises:
        ScenarioError: unknown key, wrong type, bad override or out-of-range value, naming the
            field; FileNotFoundError-like cases are reported as ScenarioError too.
    """
    path = Path(path) if path is not None else DEFAULT_SCENARIO
    if not path.is_file():
        alt = DIAGRAMS_DIR / path
        alt_yaml = DIAGRAMS_DIR / f"{path}.yaml"
        if alt.is_file():
            path = alt
        elif alt_yaml.is_file():
            path = alt_yaml
        else:
            names = sorted(f.stem for f in DIAGRAMS_DIR.glob("*.yaml"))
            close = difflib.get_close_matches(path.stem, names, n=1, cutoff=0.6)
            hint = f"did you mean {close[0]}?" if close else f"the names there: {', '.join(names)}"
            raise ScenarioError(
                f"scenario file {path} does not exist, nor {alt_yaml.name} in {DIAGRAMS_DIR} "
                f"({hint})"
            )
    try:
        raw = yaml_load_data(path.read_text())
    except Exception as err:
        raise _wrap_yaml_error(err, f"scenario {path} is not YAML") from None
    try:
        check_schema(raw)
    except ScenarioError as err:
        raise _wrap_yaml_error(err, f"scenario {path}") from None
    try:
        scenario = yaml_load_typed(schema=Scenario, filename=str(path))
    except Exception as err:  # the loader raises RuntimeError / KeyError / TypeError
        raise _wrap_yaml_error(err, f"scenario {path}") from None
    if overrides:
        scenario = apply_overrides(scenario, overrides)
    validate(scenario)
    return scenario


def load_scenario_text(text: str, overrides: list[str] | None = None) -> Scenario:
    """Load a scenario from YAML text (as sweep workers receive it), then validate."""
    try:
        check_schema(yaml_load_data(text))
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except Exception as err:  # ScenarioError from the schema walk, or the loader's own
        raise _wrap_yaml_error(err, "scenario text") from None
    if overrides:
        scenario = apply_overrides(scenario, overrides)
    validate(scenario)
    return scenario


def apply_overrides(scenario: Scenario, overrides: list[str]) -> Scenario:
    """Apply ``dotted.key=value`` overrides through the typed YAML loader.

    The value is parsed as YAML (``0.5`` is a float, ``[1, 2]`` a list, ``point`` a string) and
    loaded onto a copy of ``scenario``, so types are checked exactly as in a file.
    """
    for item in overrides:
        if "=" not in item:
            raise ScenarioError(f"override {item!r} is not of the form dotted.key=value")
        key, value = item.split("=", 1)
        key = key.strip()
        parts = key.split(".")
        if not all(parts):
            raise ScenarioError(f"override {item!r}: empty key part in {key!r}")
        try:
            parsed = yaml_load_data(value) if value.strip() else ""
        except Exception as err:
            raise ScenarioError(f"override {key}: value {value!r} is not YAML ({err})") from None
        nested: object = parsed
        for part in reversed(parts):
            nested = {part: nested}
        try:
            check_schema(nested)
        except ScenarioError as err:
            raise ScenarioError(f"override {key}={value}: {err}") from None
        text = _dump_plain(nested)
        try:
            scenario = yaml_load_typed(schema=Scenario, data=text, defaults=scenario)
        except Exception as err:
            raise ScenarioError(f"override {key}={value}: {err}") from None
    return scenario


def add_override_argument(
    parser, help: str = "override a scenario field, e.g. --set planner.e_des=0.3 (repeatable)"
) -> None:
    """Give an argparse parser the repeatable ``--set dotted.key=value`` option (dest
    ``overrides``), whose values :func:`apply_overrides` takes."""
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=help
    )


def _dump_plain(data: object) -> str:
    import yaml  # PyYAML ships with Drake

    return yaml.safe_dump(data, default_flow_style=False)


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text (every field, as run), which loads back to the same scenario.

    Drake's writer leaves out an optional field that is None (an optional setting that is
    off); it is written here as ``null``, in its place: left out, it would load back as its
    default (e.g. planner.freeze_phase = 0.3 for an unfrozen plan).
    """
    return _with_nulls(yaml_dump_typed(scenario).splitlines(), scenario, "") + "\n"


def _with_nulls(lines: list[str], obj: object, indent: str) -> str:
    """``lines`` (Drake's dump of dataclass ``obj``, keys at ``indent``) with ``name: null``
    written for each None field of ``obj`` and of its dataclass fields, in schema order."""
    names = [f.name for f in dc.fields(obj)]
    for i, name in enumerate(names):
        value = getattr(obj, name)
        starts = {m: k for k, line in enumerate(lines) if (m := _key(line, indent)) is not None}
        if value is None:
            later = [starts[n] for n in names[i + 1 :] if n in starts]
            lines.insert(min(later, default=len(lines)), f"{indent}{name}: null")
        elif dc.is_dataclass(value) and name in starts:
            k = starts[name] + 1
            end = min([j for j in starts.values() if j >= k], default=len(lines))
            lines[k:end] = _with_nulls(lines[k:end], value, indent + "  ").splitlines()
    return "\n".join(lines)


def _key(line: str, indent: str) -> str | None:
    """The mapping key ``line`` starts at exactly ``indent``, else None."""
    if not line.startswith(indent) or line[len(indent) : len(indent) + 1] in (" ", "-", ""):
        return None
    key, sep, _ = line[len(indent) :].partition(":")
    return key if sep and key.isidentifier() else None


def scenario_dict(scenario: Scenario) -> dict:
    """The scenario as a plain dict (for summary.json)."""
    return dc.asdict(scenario)


def _check(cond: bool, field: str, value: object, limit: str) -> None:
    if not cond:
        raise ScenarioError(f"{field} = {value!r} is out of range: {limit}")


def _check_finite(obj: object, path: str) -> None:
    """Every float anywhere in the scenario must be finite (no NaN, no inf)."""
    if dc.is_dataclass(obj):
        for f in dc.fields(obj):
            _check_finite(getattr(obj, f.name), f"{path}.{f.name}" if path else f.name)
    elif isinstance(obj, list):
        for i, item in enumerate(obj):
            _check_finite(item, f"{path}[{i}]")
    elif isinstance(obj, float):
        _check(math.isfinite(obj), path, obj, "must be finite")


def walking_config_of(scenario: Scenario) -> WalkingConfig:
    """What the walking systems run with in ``scenario``: its planner, swing and controller
    settings as the systems honour them and the LIP they plan with on its floor
    (:func:`lipwalk_drake.control_config.walking_config`).

    Raises:
        ValueError: controller.mode is "hold" (no walking controller).
    """
    s = scenario
    return walking_config(s.planner, s.swing, s.controller, s.contact.mu)


def validate(s: Scenario) -> None:
    """Reject values the simulation cannot honour, naming the field, its value and the limit.

    Raises:
        ScenarioError: on the first offending field.
    """
    from lipwalk_drake.model import NQ, NV

    _check_finite(s, "")

    _check(s.duration > 0, "duration", s.duration, "must be > 0 s")
    _check(
        0 < s.plant.time_step <= 0.005,
        "plant.time_step",
        s.plant.time_step,
        "must be in (0, 0.005] s",
    )
    approx = ("sap", "similar", "lagged")
    _check(
        s.plant.discrete_contact_approximation in approx,
        "plant.discrete_contact_approximation",
        s.plant.discrete_contact_approximation,
        f"one of {approx} (tamsi is deprecated)",
    )
    models = ("point", "hydroelastic", "hydroelastic_with_fallback")
    _check(
        s.plant.contact_model in models,
        "plant.contact_model",
        s.plant.contact_model,
        f"one of {models}",
    )
    c = s.contact
    _check(c.mu > 0, "contact.mu", c.mu, "must be > 0")
    _check(c.point_stiffness > 0, "contact.point_stiffness", c.point_stiffness, "must be > 0")
    _check(
        c.hunt_crossley_dissipation >= 0,
        "contact.hunt_crossley_dissipation",
        c.hunt_crossley_dissipation,
        "must be >= 0",
    )
    _check(c.relaxation_time >= 0, "contact.relaxation_time", c.relaxation_time, "must be >= 0")
    _check(
        c.hydroelastic_modulus > 0,
        "contact.hydroelastic_modulus",
        c.hydroelastic_modulus,
        "must be > 0 Pa",
    )
    _check(c.resolution_hint > 0, "contact.resolution_hint", c.resolution_hint, "must be > 0 m")
    for i, p in enumerate(s.pushes):
        _check(p.duration >= 0, f"pushes[{i}].duration", p.duration, "must be >= 0 s")
        _check(p.start >= 0, f"pushes[{i}].start", p.start, "must be >= 0 s")
        for name in ("force_x", "force_z"):
            v = getattr(p, name)
            _check(math.isfinite(v), f"pushes[{i}].{name}", v, "must be finite")
    _check(len(s.initial.q) in (0, NQ), "initial.q", s.initial.q, f"empty or {NQ} values")
    _check(len(s.initial.v) in (0, NV), "initial.v", s.initial.v, f"empty or {NV} values")
    try:
        check_configs(s.planner, s.swing, s.controller, c.mu)
    except ValueError as err:
        raise ScenarioError(str(err)) from None
    _check(
        s.output.meshcat_port == 0 or 1024 <= s.output.meshcat_port <= 65535,
        "output.meshcat_port",
        s.output.meshcat_port,
        "0 (any free) or in [1024, 65535]",
    )
    _check(s.output.replay_fps > 0, "output.replay_fps", s.output.replay_fps, "must be > 0")
    _check(
        0 < s.output.log_period <= 0.1,
        "output.log_period",
        s.output.log_period,
        "must be in (0, 0.1] s",
    )
    validate_speed_commands(s)


def validate_speed_commands(scenario) -> None:
    """Each command: t >= 0 [s], finite, times non-decreasing, 0 <= e_des <= E_max (eq 12).

    Raises:
        ScenarioError: naming ``speed_commands[i].<field>``, its value and the limit.
    """
    s = scenario
    e_max = energy_bound(s.planner, s.swing, s.controller, s.contact.mu).e_max
    last = -math.inf
    for i, c in enumerate(scenario.speed_commands):
        where = f"speed_commands[{i}]"
        if not (math.isfinite(c.t) and c.t >= 0.0):
            raise ScenarioError(f"{where}.t = {c.t!r} is out of range: must be >= 0 s")
        if c.t < last:
            raise ScenarioError(
                f"{where}.t = {c.t!r} is out of range: must be >= the previous command's {last!r} s"
            )
        last = c.t
        if not (math.isfinite(c.e_des) and 0.0 <= c.e_des <= e_max):
            raise ScenarioError(
                f"{where}.e_des = {c.e_des!r} is out of range: must be in [0, E_max = "
                f"{e_max:.4f}] J/kg (eq 12)"
            )
