"""``params.yaml`` as a whole: the schema of every env block's kind (:mod:`pcrl.envs`) over the
shared blocks (:mod:`pcrl.config`).

``load_params`` validates the whole file before a stage does any work and turns every problem
into one :class:`ConfigError` line naming the key, e.g.
``params.yaml: envs.umaze.collect.trajectories: must be greater than 0 (got -5)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import Field, TypeAdapter, ValidationError, model_validator

from pcrl.config import GEODESIC_METHODS, Block, PpoConfig, StatisticsConfig
from pcrl.envs import BROKEN, KINDS, EnvConfig
from pcrl.errors import ConfigError, first_line

MAX_SEEDS = 100
"""The most seeds a params file may list (the paper uses 5; intervals over 100 seeds are tight)."""


class Params(Block):
    env: str
    """The environment the pipeline runs on: a key of ``envs``."""
    seeds: Annotated[list[Annotated[int, Field(ge=0)]], Field(min_length=1, max_length=MAX_SEEDS)]
    """PPO seeds; ``train_ppo`` trains every (scheme, seed) run and keeps those whose receipts stand.
    At most :data:`MAX_SEEDS`: a thousand seeds are thousands of runs, which nobody means."""
    statistics: StatisticsConfig
    ppo_presets: dict[str, dict[str, Any]]
    """Named sets of ``ppo`` settings an env block takes with ``ppo.preset``."""
    envs: dict[str, EnvConfig]

    @model_validator(mode="before")
    @classmethod
    def _apply_ppo_presets(cls, raw: Any) -> Any:
        """Each env's ``ppo`` block with its preset's settings merged over it."""
        if not isinstance(raw, dict) or not isinstance(raw.get("envs"), dict):
            return raw
        presets = raw.get("ppo_presets") or {}
        if isinstance(presets, dict):
            for name, preset in presets.items():
                _check_preset(name, preset)
        envs = {}
        for name, env in raw["envs"].items():
            ppo = env.get("ppo") if isinstance(env, dict) else None
            preset = ppo.get("preset") if isinstance(ppo, dict) else None
            if preset is not None:
                if preset not in presets or not isinstance(presets[preset], dict):
                    known = ", ".join(map(repr, presets)) or "none"
                    raise ValueError(f"envs.{name}.ppo.preset: {preset!r} is not one of ppo_presets ({known})")
                env = {**env, "ppo": {**ppo, **presets[preset]}}
            envs[name] = env
        return {**raw, "envs": envs}

    @model_validator(mode="after")
    def _env_is_known(self) -> Params:
        if self.env not in self.envs:
            raise ValueError(f"env: unknown environment {self.env!r}; known: {', '.join(self.envs)}")
        twice = sorted({seed for seed in self.seeds if self.seeds.count(seed) > 1})
        if twice:
            listed = ", ".join(map(str, twice))
            raise ValueError(f"seeds: {listed} listed more than once; each seed is one run per scheme")
        return self

    @property
    def active(self) -> Any:
        return self.envs[self.env]


def _check_preset(name: str, preset: Any) -> None:
    """Raises ValueError naming ``ppo_presets.<name>.<key>`` unless every key of the preset is a
    ``ppo`` setting and its value one that setting takes, whether or not an env uses the preset."""
    if not isinstance(preset, dict):
        raise ValueError(f"ppo_presets.{name}: expected a mapping of ppo settings")
    for key, value in preset.items():
        field = PpoConfig.model_fields.get(key)
        if field is None or key in ("preset", "schemes"):
            raise ValueError(f"ppo_presets.{name}.{key}: not a ppo setting a preset can set")
        try:
            kind = Annotated[field.annotation, *field.metadata] if field.metadata else field.annotation
            TypeAdapter(kind).validate_python(value)
        except ValidationError as err:
            raise ValueError(f"ppo_presets.{name}.{key}: {err.errors()[0]['msg']} (got {value!r})") from None


class _NoAliasLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing an alias where it meets one: a file of nested aliases (a
    "billion laughs") would exhaust DVC's memory before any stage runs."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            alias = self.peek_event()
            raise ConfigError(
                f"{self.name}: line {alias.start_mark.line + 1}: YAML aliases (*{alias.anchor}) are not allowed; "
                "write values out"
            )
        return super().compose_node(parent, index)


class _NoAliasDumper(yaml.SafeDumper):
    """PyYAML's safe dumper, writing a value that appears twice out twice instead of as an alias."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def dump_params(raw: dict[str, Any]) -> str:
    """``raw`` as a params file :func:`load_params` reads back: keys in their order, no aliases
    (a block copied into two envs is written out in both)."""
    return yaml.dump(raw, Dumper=_NoAliasDumper, sort_keys=False)


def load_params(path: str | Path = "params.yaml") -> Params:
    """Reads and validates ``params.yaml``.

    Raises:
        ConfigError: one line, ``<file>: <key>: <problem>``.
    """
    path = Path(path)
    if BROKEN:
        raise ConfigError(BROKEN[0])
    try:
        with open(path, encoding="utf-8") as stream:  # the stream's name is the path the errors give
            raw = yaml.load(stream, Loader=_NoAliasLoader)  # noqa: S506 (a SafeLoader)
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"{path}: cannot read params: {first_line(err)}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    try:
        return Params.model_validate(raw)
    except ValidationError as err:
        raise ConfigError(f"{path}: {_first_problem(err, raw)}") from None


def _first_problem(err: ValidationError, raw: dict[str, Any]) -> str:
    # Errors inside the active env are the ones that matter; report those first.
    active = [e for e in err.errors() if e["loc"][:2] == ("envs", raw.get("env"))]
    problem = (active or err.errors())[0]
    # Pydantic puts a union's tag into the path: the env block's ``kind`` (envs.X.<kind>.key) and
    # the geodesic ``method`` (....geodesic.<method>.key). Drop them.
    path = problem["loc"]
    loc = [
        str(p)
        for i, p in enumerate(path)
        if not ((i == 2 and p in KINDS) or (i > 0 and path[i - 1] == "geodesic" and p in GEODESIC_METHODS))
    ]
    msg = problem["msg"].removeprefix("Value error, ")
    if problem["type"] == "value_error" and isinstance(problem.get("input"), dict):
        # A block's own check names the key it is about first ("batch_size: ..."): part of the path.
        key, sep, rest = msg.partition(": ")
        if sep and key.split(".")[0] in problem["input"]:
            loc, msg = [*loc, *key.split(".")], rest
    if problem["type"] == "union_tag_invalid":
        msg = f"{problem['ctx']['tag']!r} is not one of {problem['ctx']['expected_tags']}"
    if not loc:  # a top-level check: its message starts with the key
        return msg
    if (
        "input" in problem
        and problem["type"] not in ("missing", "value_error")
        and not isinstance(problem["input"], (dict, list))
    ):
        msg += f" (got {problem['input']!r})"
    return f"{'.'.join(loc)}: {msg}"


def main() -> None:
    """``python -m pcrl.params [FILE]``: validates a params file (``params.yaml`` by default) before
    DVC reads it (``make repro`` and ``make paper`` run it first); one line and exit 1 on a problem."""
    import sys

    path = sys.argv[1] if len(sys.argv) > 1 else "params.yaml"
    try:
        load_params(path)
    except ConfigError as err:
        print(f"params: error: {err}", file=sys.stderr)
        raise SystemExit(1) from None


if __name__ == "__main__":
    main()
