"""The settings a bench, sweep or ablation varies: `--policy-config POLICY=FILE`,
`--world-config FILE` and `--set KEY=VALUE`.

    --policy-config vlm_social_nav=ablation.yaml     # a mapping of that policy's options
    --world-config world.yaml                         # a mapping of WorldConfig fields
    --set vlm_social_nav.planner.gamma=0              # POLICY.PATH=VALUE into its options
    --set vlm_social_nav.advisor.half_life_s=1.0
    --set world.dt=0.1                                # world.PATH=VALUE into the WorldConfig

The result is plain data: per policy a mapping of its options (`BenchConfig.policy_options`)
and a mapping of WorldConfig fields (`BenchConfig.world_config`), holding only what was given,
so results.json records the change and not every default. A value is read as a YAML scalar
(`0` an int, `1.0` a float, `true` a bool, `oracle` a string). Each key of a `--set` path is
checked against the fields at its level as it is walked (the first unknown one is named, with
the keys allowed there); the merged mapping is then validated by the policy's options model
(or WorldConfig), so a bad value is a one-line error too. Below a free mapping (a field typed
`dict`, e.g. `vlm_options` or `planner.critics`) keys are checked by that final validation.

A `--set` into a mapping field that was not given starts from that field's default (so
`--set vlm_social_nav.planner.critics.social.w_l=2` keeps the other critics, which a partial
`critics` mapping would drop: it lists the critics that score).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, get_args, get_origin

from pydantic import BaseModel

from vlm_social_nav.io import InputError, load_yaml_mapping, validate_model

WORLD = "world"  # the first key of a --set path into the WorldConfig


def extra_keys(model: type[BaseModel]) -> tuple[str, ...]:
    """Keys a model accepts beside its fields: DWAConfig's alpha, beta and gamma (aliases of
    critic weights, resolved by its validator)."""
    from vlm_social_nav.planner.config import ALIASES, DWAConfig

    return tuple(ALIASES) if issubclass(model, DWAConfig) else ()


def _find(annotation: Any, want: Any) -> Any:
    """The first type in `annotation` (itself, or an arm of a union such as `X | None`) for
    which `want(type)` holds; a mapping's value type is not looked into."""
    if isinstance(annotation, type) and want(annotation):
        return annotation
    if get_origin(annotation) in (dict, list, tuple):
        return None
    for arg in get_args(annotation):
        found = _find(arg, want)
        if found is not None:
            return found
    return None


def _is_model(kind: Any) -> bool:
    return isinstance(kind, type) and issubclass(kind, BaseModel)


def _is_mapping(annotation: Any) -> bool:
    if annotation is dict or get_origin(annotation) is dict:
        return True
    return any(_is_mapping(arg) for arg in get_args(annotation))


def _plain(value: Any) -> Any:
    """Config objects as plain data (JSON types)."""
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


class _Level:
    """One level of a --set path: which keys it allows and what each key holds."""

    def __init__(self, kind: Any) -> None:
        self.kind = kind  # a pydantic model class, a dataclass type, or None (a free mapping)

    def allowed(self) -> list[str] | None:
        if self.kind is None:
            return None
        if _is_model(self.kind):
            return [*self.kind.model_fields, *extra_keys(self.kind)]
        return [f.name for f in dataclasses.fields(self.kind)]

    def child(self, key: str) -> tuple[_Level | None, Any]:
        """The next level under `key` (None: `key` holds a value) and where it starts when it
        was not given."""
        if self.kind is None:
            return _Level(None), {}
        if not _is_model(self.kind):
            return None, None  # a dataclass's fields are numbers (RobotLimits)
        if key not in self.kind.model_fields:
            return None, None  # an alias (gamma): a value
        field = self.kind.model_fields[key]
        if _is_mapping(field.annotation):
            return _Level(None), _plain(field.get_default(call_default_factory=True)) or {}
        kind = _find(field.annotation, _is_model) or _find(
            field.annotation, dataclasses.is_dataclass
        )
        return (_Level(kind), {}) if kind is not None else (None, None)


def parse_assignment(text: str) -> tuple[list[str], Any]:
    """`KEY.PATH=VALUE` -> (["KEY", "PATH"], VALUE read as a YAML scalar)."""
    import yaml

    key, sep, raw = text.partition("=")
    keys = key.strip().split(".")
    if not sep or not key.strip() or any(not k for k in keys):
        raise InputError(f"--set {text!r}: expected KEY=VALUE with a dotted KEY, e.g. world.dt=0.1")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    return keys, value


def set_path(
    data: Mapping[str, Any],
    keys: Sequence[str],
    value: Any,
    model: type[BaseModel],
    where: str,
    root: str = "",
) -> dict[str, Any]:
    """A copy of `data` (a mapping of `model`'s fields) with `value` at `keys`; InputError
    naming the first unknown key and the keys allowed at its level (`root`: the name of the
    top level in messages, e.g. the policy)."""
    top = _plain(dict(data))
    node = top
    level: _Level | None = _Level(model)
    for i, key in enumerate(keys):
        here = ".".join([root, *keys[:i]] if root else keys[:i]) or model.__name__
        allowed = level.allowed() if level is not None else None
        if allowed is not None and key not in allowed:
            raise InputError(
                f"{where}: unknown key {key!r} in {here}; allowed keys: {', '.join(allowed)}"
            )
        if i == len(keys) - 1:
            node[key] = value
            return top
        assert level is not None
        nxt, start = level.child(key)
        if nxt is None:
            raise InputError(f"{where}: {'.'.join(keys[: i + 1])} is a value, not a mapping")
        current = node.get(key)
        if current is None:
            current = start
        elif not isinstance(current, Mapping):
            raise InputError(f"{where}: {'.'.join(keys[: i + 1])} is a value, not a mapping")
        node[key] = dict(current)
        node = node[key]
        level = nxt
    return top


def check_policy_options(policy: str, options: Mapping[str, Any], source: str) -> None:
    """InputError (one line per problem) when `options` are not valid for `policy`."""
    from vlm_social_nav.policies.base import policy_options_model

    validate_model(policy_options_model(policy), dict(options), source)


def check_world_config(world: Mapping[str, Any], source: str) -> None:
    from vlm_social_nav.sim.world import WorldConfig

    validate_model(WorldConfig, dict(world), source)


def load_settings(
    policies: Sequence[str],
    policy_configs: Sequence[str] = (),
    world_config: str | Path | None = None,
    assignments: Sequence[str] = (),
) -> tuple[dict[str, dict[str, Any]], dict[str, Any]]:
    """(policy options per policy, WorldConfig fields) from the command-line options, in
    this order: each policy's file, the world file, then every `--set` in turn (a later one
    wins). InputError, one line, naming the file or the --set and the field."""
    options: dict[str, dict[str, Any]] = {}
    for item in policy_configs:
        policy, sep, path = item.partition("=")
        if not sep or not policy or not path:
            raise InputError(f"--policy-config {item!r}: expected POLICY=FILE")
        if policy not in policies:
            raise InputError(
                f"--policy-config {item!r}: policy {policy!r} is not run; "
                f"the policies are {', '.join(policies)}"
            )
        data = load_yaml_mapping(path, "policy config")
        check_policy_options(policy, data, f"--policy-config {path}")
        options[policy] = {**options.get(policy, {}), **data}
    world: dict[str, Any] = {}
    if world_config is not None:
        world = load_yaml_mapping(world_config, "world config")
        check_world_config(world, f"--world-config {world_config}")
    for text in assignments:
        keys, value = parse_assignment(text)
        options, world = assign(options, world, keys, value, policies, f"--set {text}")
    return options, world


def assign(
    options: Mapping[str, Mapping[str, Any]],
    world: Mapping[str, Any],
    keys: Sequence[str],
    value: Any,
    policies: Sequence[str],
    where: str,
) -> tuple[dict[str, dict[str, Any]], dict[str, Any]]:
    """Copies of (policy options, world config) with `value` at the dotted path `keys`
    (POLICY.FIELD... or world.FIELD...), validated; InputError, one line, otherwise."""
    from vlm_social_nav.policies.base import policy_options_model
    from vlm_social_nav.sim.world import WorldConfig

    options = {name: dict(o) for name, o in options.items()}
    world = dict(world)
    head, rest = keys[0], list(keys[1:])
    if head != WORLD and head not in policies:
        raise InputError(
            f"{where}: unknown key {head!r}; allowed keys: {', '.join([*policies, WORLD])} "
            "(a policy that is run, or world)"
        )
    if not rest:
        raise InputError(f"{where}: name a field under {head!r}, e.g. {head}.FIELD=VALUE")
    if head == WORLD:
        world = set_path(world, rest, value, WorldConfig, where, WORLD)
        check_world_config(world, where)
    else:
        model = policy_options_model(head)
        options[head] = set_path(options.get(head, {}), rest, value, model, where, head)
        check_policy_options(head, options[head], where)
    return options, world
