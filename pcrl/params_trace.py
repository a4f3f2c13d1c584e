"""Which params a stage reads: a recording view of :class:`~pcrl.config.Params`.

With ``PCRL_TRACE_PARAMS=<file>`` set, :func:`pcrl.cli.run` hands the stage a :class:`Traced`
view instead of the params themselves, and every key the stage reads is appended to ``<file>`` as
``<stage>\\t<dotted key>`` (e.g. ``train_cpc\\tenvs.umaze.cpc.epochs``). The test suite runs the
pipeline that way and checks the keys against each stage's ``params:`` in ``dvc.yaml``, so a stage
cannot read a value that DVC does not track.

What counts as a read:

- a field whose value is not a block (a number, a string, a list): that key;
- a method or computed property of a block (``model_dump()``, ``ppo.n_evals``): the whole block,
  since it may use any field of it;
- ``params.active``: nothing by itself (the env's key is in every templated path already); what is
  then read from the env block counts under ``envs.<env>``;
- anything under ``envs.<env>.ppo``: also ``ppo_presets``, where the block's values may come from
  (``ppo.preset``; ``load_params`` merges them before a stage sees them).

The view pickles as itself, so runs in worker processes (``train_ppo``) record their reads too.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

from pydantic import BaseModel

TRACE_ENV = "PCRL_TRACE_PARAMS"
_PPO_BLOCK = re.compile(r"envs\.[^.]+\.ppo(\.|$)")


class Traced:
    """A read-only view of a params block that records the dotted keys read through it."""

    __slots__ = ("_block", "_key", "_log", "_stage")

    def __init__(self, block: BaseModel, key: str, log: str, stage: str) -> None:
        object.__setattr__(self, "_block", block)
        object.__setattr__(self, "_key", key)
        object.__setattr__(self, "_log", log)
        object.__setattr__(self, "_stage", stage)

    @property  # type: ignore[misc]
    def __class__(self) -> type:  # isinstance() and pattern matching see the block's own type
        return type(self._block)

    def __getattr__(self, name: str) -> Any:
        block = self._block
        if name == "active" and hasattr(type(block), "active"):
            return Traced(block.active, f"envs.{block.env}", self._log, self._stage)
        value = getattr(block, name)
        if name not in type(block).model_fields:
            self._record(self._key)
            return value
        key = f"{self._key}.{name}" if self._key else name
        if isinstance(value, BaseModel):
            return Traced(value, key, self._log, self._stage)
        self._record(key)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"params are read-only ({name})")

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return Traced, (self._block, self._key, self._log, self._stage)

    def __repr__(self) -> str:
        return f"Traced({self._key or 'params'})"

    def _record(self, key: str) -> None:
        with open(self._log, "a") as f:
            f.write(f"{self._stage}\t{key}\n")
            if _PPO_BLOCK.match(key):  # its values may come from a preset
                f.write(f"{self._stage}\tppo_presets\n")


def traced(params: BaseModel, stage: str) -> BaseModel:
    """``params`` as a :class:`Traced` view when ``PCRL_TRACE_PARAMS`` names a file, else as is."""
    log = os.environ.get(TRACE_ENV)
    if not log:
        return params
    return Traced(params, "", str(Path(log).resolve()), stage)  # type: ignore[return-value]

