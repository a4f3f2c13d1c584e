"""What produced each committed study result, and whether HEAD would change it.

A study (``python -m studies.<name>``) runs outside the DAG, so neither DVC nor the envs' records
(:mod:`pcrl.reporting.provenance`) track it. Instead it records, beside every output it commits,
``<output>.study.json``: per part (an env of the attribution study, a preset of the GridWorld one,
the whole output for the others) the commit and CPU it ran on, its command, the digest of every
file its code executes (the study's own modules, and the project modules and stages it runs with
everything they import, both registries whole), the values of the params it read, the digest of
every file it wrote, and the record of every env whose pipeline results it read. The check
recomputes the same from HEAD and names what differs; an output of :data:`STUDIES` without a
record is ``unknown``, with the commit that last changed it.

    python -m pcrl.reporting.study_provenance            # every study output: current, stale or unknown, and why
    python -m pcrl.reporting.study_provenance --check    # the same, exit 1 unless every one is current
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import subprocess
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pcrl.atomic import write_json
from pcrl.codebase import ROOT, digest, module_file
from pcrl.errors import DataError, PipelineError, first_line
from pcrl.params import Params
from pcrl.reporting import console
from pcrl.reporting.provenance import (
    RECORD,
    SAME,
    Finding,
    _code_differences,
    _few,
    check,
    closure,
    commit,
    file_digest,
    machine,
    param_values,
    print_findings,
    read_record,
    read_yaml,
)
from pcrl.rl.rewards import NEEDS_ONLINE

STUDIES: dict[str, tuple[str, ...]] = {
    "studies.attribution": ("metrics/attribution.json",),
    "studies.gridworld_schemes": tuple(f"metrics/gridworld_schemes/{arm}" for arm in ("sb3", "ppo2", "centred")),
    "studies.cluster_entry": ("metrics/gridworld_schemes/cluster_entry.json",),
    "studies.halfcheetah_raw": ("metrics/halfcheetah/raw_reward.json",),
    "studies.latent_seeds": ("metrics/latent_seeds.json", "metrics/latent_variants.json"),
    "studies.reacher_inputs": ("metrics/reacher_features/inputs.json",),
}
"""Each study and the committed outputs the docs read (a file, or a folder of them)."""


def _keys(path: Path, depth: int = 1) -> list[str]:
    """The keys of a JSON file's object, ``depth`` levels down joined by ``/`` (``sb3/umaze``)."""
    names, level = [""], [json.loads(path.read_text())]
    for _ in range(depth):
        pairs = [(f"{n}/{k}".lstrip("/"), v) for n, node in zip(names, level) for k, v in node.items()]
        names, level = [n for n, _ in pairs], [v for _, v in pairs]
    return names


def _entry_digest(path: Path, part: str) -> str | None:
    """The digest of the entry ``part`` (``sb3/umaze``: two levels down) of a JSON file, or None
    when the file or the entry is not there."""
    try:
        entry = json.loads(path.read_text())
        for key in part.split("/"):
            entry = entry[key]
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return None
    return digest(json.dumps(entry, sort_keys=True).encode())[:16]


def _output_digest(folder: Path, name: str) -> str | None:
    """A record's ``outputs`` key: a file relative to ``folder``, or ``file#part`` for an entry."""
    file, _, part = name.partition("#")
    if part:
        return _entry_digest(folder / file, part)
    return file_digest(folder / file) if (folder / file).is_file() else None


def _folders(path: Path) -> list[str]:
    return sorted(p.name for p in path.iterdir() if p.is_dir())


KEYED: dict[str, int] = {
    "metrics/attribution.json": 1,
    "metrics/gridworld_schemes/cluster_entry.json": 2,
    "metrics/latent_seeds.json": 1,
    "metrics/latent_variants.json": 1,
}
"""JSON outputs whose parts are its keys, ``depth`` levels down: a part's record holds the digest
of its own entry, so that a later run of another part, rewriting the file, leaves it current."""
OUTPUT_PARTS: dict[str, Callable[[Path], list[str]]] = {
    **{output: lambda path, depth=depth: _keys(path, depth) for output, depth in KEYED.items()},
    **{f"metrics/gridworld_schemes/{arm}": _folders for arm in ("sb3", "ppo2", "centred")},
}
"""The parts an output of several holds, named as its study's record names them (an env, or
``preset/env``): a part the output holds and the record does not is ``unknown``. An output not
listed is one part."""
SELF = "pcrl.reporting.study_provenance"
"""This module (the record keeping: no part of what a study computes), also when run with ``-m``."""
SUFFIX = ".study.json"
PARTS = ("code", "params", "outputs")
IGNORED = frozenset({"schemes", "workers", "backend", "ray_cpus"})
"""Keys of a ``ppo`` block a study's record leaves out: the schemes it trains are its own (its
command or arms set them), and where runs execute changes no result. An env block's ``online``
block is left out too, unless the part trains an online scheme: nothing else reads it."""


def record_path(output: str | Path) -> Path:
    """``metrics/x.json`` -> ``metrics/x.study.json``; a folder ``metrics/a/b`` -> ``metrics/a/b.study.json``."""
    output = Path(output)
    return output.with_name((output.stem if output.suffix == ".json" else output.name) + SUFFIX)


def study_files(
    module: str, stages: Iterable[str], root: Path = ROOT, env: Any = None, schemes: Iterable[str] = ()
) -> list[str]:
    """The files ``python -m <module>`` executes, with the ``stages`` it runs as subprocesses: its
    own ``studies`` modules, and every project module they import or run, with what those import.
    With ``env`` (an env block) the two registries count with only that env's kind and the
    ``schemes`` it trains (as a stage's do, :mod:`pcrl.registry_code`); without, whole."""
    own, project, todo = set(), {f"stages.{s}" for s in stages}, ["studies", module]
    while todo:
        name = todo.pop()
        path = module_file(name, root)
        if path is None:
            raise DataError(f"{name}: no such study module under {root}")
        if name in own:
            continue
        own.add(name)
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            for imported in names:
                top = imported.split(".")[0]
                if top == "studies" and module_file(imported, root) is not None:
                    todo.append(imported)
                elif top in ("pcrl", "stages") and module_file(imported, root) is not None and imported != SELF:
                    project.add(imported)
    files = {module_file(name, root).relative_to(root).as_posix() for name in own}
    if env is None:
        return sorted(files | closure(sorted(project), root))
    from pcrl.registry_code import kind_module
    from pcrl.rl.rewards import SCHEMES

    project |= {kind_module(env), *(SCHEMES[name].build.__module__ for name in schemes)}
    return sorted(files | closure(sorted(project), root, discover=False))


def _code_now(root: Path) -> dict[str, str]:
    """The digest of every project and study file under ``root``."""
    files = sorted(p for top in ("pcrl", "stages", "studies") for p in (root / top).rglob("*.py"))
    return {p.relative_to(root).as_posix(): file_digest(p) for p in files}


AT_START = _code_now(ROOT)
"""The code as it was when this module was first imported: a study imports it before it runs
anything, so that its record can name the code it ran, not what was edited while it ran."""
COMMIT_AT_START = commit(ROOT, extra=("studies",))
"""The commit checked out then (``+dirty`` with uncommitted edits)."""


def _params(keys: Sequence[str], raw: dict[str, Any], schemes: Sequence[str]) -> dict[str, Any]:
    """The values of dotted ``keys`` in ``raw`` (params.yaml) as a part training ``schemes`` reads
    them (:func:`_read_by`)."""
    return {key: _read_by(value, key, schemes) for key, value in param_values(list(keys), "", raw).items()}


def _read_by(value: Any, key: str, schemes: Sequence[str]) -> Any:
    """``value`` of dotted ``key`` without what a part training ``schemes`` does not depend on:
    :data:`IGNORED` in ppo blocks, and an env block's ``online`` block unless one of ``schemes``
    is online."""
    online = bool(set(schemes) & NEEDS_ONLINE)

    def strip(node: Any, path: tuple[str, ...]) -> Any:
        if not isinstance(node, dict):
            return node
        env_block = len(path) == 2 and path[0] == "envs"
        return {k: strip(v, (*path, k)) for k, v in node.items()
                if not (path[-1] == "ppo" and k in IGNORED or env_block and k == "online" and not online)}  # fmt: skip

    return strip(value, tuple(key.split(".")))


def _written(output: Path, folder: Path) -> dict[str, str]:
    """The digest of every file of ``output`` (a file or folder), by its path relative to ``folder``
    (the record's: a record moves with its outputs)."""
    files = sorted(p for p in output.rglob("*") if p.is_file()) if output.is_dir() else [output]
    return {Path(os.path.relpath(f, folder)).as_posix(): file_digest(f) for f in files if not f.name.endswith(SUFFIX)}


def _upstream(source: str, root: Path) -> str | None:
    """The digest of what an env's record says about its results (``source`` an env), or of a
    study's record (``source`` a study output's path); None without one."""
    if "/" in source:
        path = record_path(root / source)
        return file_digest(path) if path.is_file() else None
    kept = read_record(root / "metrics" / source / RECORD)
    return None if kept is None else digest(json.dumps({k: kept[k] for k in SAME}, sort_keys=True).encode())[:16]


@dataclass(frozen=True)
class Part:
    """What one part of a study output was made from."""

    keys: Sequence[str]
    """Dotted keys of the params file it read (``envs.umaze``, ``statistics``)."""
    env: str | None = None
    """The env it ran: its kind's module counts, not every kind's (None: every kind and scheme)."""
    schemes: Sequence[str] = ()
    """The schemes it trained (with ``env``)."""
    stages: Sequence[str] = ()
    """Pipeline stages it ran (``train_cpc``), as subprocesses."""
    reads: Sequence[str] = ()
    """Envs whose pipeline results (policies, encoders), or study outputs whose files, it read."""
    written: Sequence[str | Path] = ()
    """The files or folders it wrote that are committed, when that is not the whole output."""


def record_study(
    output: str | Path,
    module: str,
    parts: Mapping[str, Part],
    *,
    params_file: str | Path,
    keep_others: bool = True,
    root: Path = ROOT,
    started: Mapping[str, str] | None = None,
) -> Path:
    """Records what made each of ``parts`` of the committed ``output`` (a file or folder), run now
    by study ``module`` with ``params_file``.
    ``keep_others`` keeps the parts an earlier record holds that this run did not make (a study
    whose output keeps them too). ``started``: the digest of every code file when the study began
    (default: :data:`AT_START` for the checkout's own studies); a file the record would name that
    changed since refuses the record. Returns the record's path."""
    output = Path(output).resolve()
    path = record_path(output)
    kept = _read(path) if keep_others and path.is_file() else {"parts": {}}
    raw = yaml.safe_load(Path(params_file).read_text())
    params = Params.model_validate(raw)
    made = {"commit": COMMIT_AT_START if root == ROOT else commit(root, extra=("studies",)), "machine": machine(),
            "command": " ".join(["python -m", module, *sys.argv[1:]])}  # fmt: skip
    for name, part in parts.items():
        written = [Path(w).resolve() for w in part.written] or [output]
        keyed = not part.written and Path(os.path.relpath(output, root)).as_posix() in KEYED
        env = None if part.env is None else params.envs[part.env]
        code = {f: file_digest(root / f) for f in study_files(module, part.stages, root, env, part.schemes)}
        before = started if started is not None else AT_START if root == ROOT else code
        if edited := sorted(f for f, d in code.items() if before.get(f) != d):
            raise DataError(f"{_few(edited)}: changed while {module} ran; run it again (no record written)")
        kept["parts"][name] = {
            **made,
            "env": part.env,
            "schemes": sorted(part.schemes),
            "stages": sorted(part.stages),
            "code": code,
            "params": _params(part.keys, raw, part.schemes),
            "reads": {source: _upstream(source, root) for source in part.reads},
            "outputs": {f"{os.path.relpath(output, path.parent)}#{name}": _entry_digest(output, name)} if keyed
            else {f: d for w in written for f, d in _written(w, path.parent).items()},
        }
    write_json(path, {"study": module, "parts": dict(sorted(kept["parts"].items()))})
    return path


def _read(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
        if not isinstance(data.get("parts"), dict) or not isinstance(data.get("study"), str):
            raise ValueError("expected study and parts")
        for name, part in data["parts"].items():
            if not isinstance(part, dict) or not all(isinstance(part.get(k), dict) for k in PARTS):
                raise ValueError(f"parts.{name} lacks code, params or outputs")
        return data
    except (ValueError, AttributeError, RecursionError) as err:
        raise DataError(f"{path}: not a study record ({first_line(err)}); run the study again") from None


def check_studies(
    root: Path = ROOT, checked_envs: dict[str, list[Finding]] | None = None, history: bool = True
) -> list[Finding]:
    """One finding per part of every study output: ``current`` when HEAD executes the same code
    with the same params and its files and the env results it read are the ones it recorded.

    Args:
        checked_envs: findings of :func:`pcrl.reporting.provenance.check` per env, if already made.
        history: name the commit that last changed an output without a record (git's log).
    """
    raw = read_yaml(root / "params.yaml")
    params = Params.model_validate(raw)
    checked = dict(checked_envs or {})
    findings = []
    for module, outputs in STUDIES.items():
        for output in outputs:
            path = record_path(root / output)
            if not path.is_file():
                last = f"; {_last_commit(output, root)}" if history else ""
                findings.append(Finding(module, output, "unknown", f"no record{last}"))
                continue
            record = _read(path)
            for name, part in sorted(record["parts"].items()):
                why = _differences(part, module, path.parent, raw, params, root, checked)
                made = f"made at {part.get('commit', '?')[:12]}"
                state = "stale" if why else "current"
                findings.append(Finding(module, f"{output} [{name}]", state, "; ".join([made, *why])))
            for name in sorted(set(_output_parts(output, root)) - set(record["parts"])):
                last = f"; its file {_last_commit(output, root)}" if history else ""
                findings.append(Finding(module, f"{output} [{name}]", "unknown", f"no record of this part{last}"))
    return findings


def _differences(part: dict[str, Any], module: str, folder: Path, raw: dict[str, Any], params: Params,
                 root: Path, checked: dict[str, list[Finding]]) -> list[str]:  # fmt: skip
    old = part["code"]
    env = part.get("env")
    if env is not None and env not in (raw.get("envs") or {}):
        return [f"env {env} is no longer in params.yaml"]
    cfg = None if env is None else params.envs[env]
    now_files = study_files(module, part.get("stages", []), root, cfg, part.get("schemes", []))
    now = {f: file_digest(root / f) for f in now_files}
    why = _code_differences(sorted(old), now_files, old, now)
    schemes = part.get("schemes", [])  # a record made before kept the online block: read alike
    changed = sorted(k for k, v in part["params"].items() if _params([k], raw, schemes)[k] != _read_by(v, k, schemes))
    if changed:
        why.append(f"params {_few(changed)}")
    edited = sorted(f for f, d in part["outputs"].items() if _output_digest(folder, f) != d)
    if edited:
        why.append(f"its files differ from what it wrote: {_few(edited)}")
    for source, seen in (part.get("reads") or {}).items():
        what = f"the study output {source}" if "/" in source else f"{source}'s pipeline results"
        if _upstream(source, root) != seen:
            why.append(f"{what} changed since it read them")
        elif "/" not in source:
            if source not in checked:
                checked[source] = check(source, root)
            if any(f.state != "current" for f in checked[source]):
                why.append(f"it read {what}, which are stale")
    return why


def _output_parts(output: str, root: Path) -> list[str]:
    """The parts the committed ``output`` holds (:data:`OUTPUT_PARTS`; none for a one-part output)."""
    lister, path = OUTPUT_PARTS.get(output), root / output
    if lister is None or not path.exists():
        return []
    try:
        return lister(path)
    except (OSError, ValueError, AttributeError, RecursionError) as err:
        raise DataError(f"{path}: not a study output ({first_line(err)}); run the study again") from None


def _last_commit(output: str, root: Path) -> str:
    try:
        done = subprocess.run(["git", "log", "-1", "--format=%h %cs", "--", output], cwd=root,
                              capture_output=True, text=True, check=True)  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return "not in git"
    return f"last committed in {done.stdout.strip()}" if done.stdout.strip() else "not committed"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--check", action="store_true", help="exit 1 unless every study output is current")
    args = p.parse_args(argv)
    try:
        findings = check_studies(ROOT)
    except PipelineError as err:
        print(f"study_provenance: error: {err}", file=sys.stderr)
        return 1
    return print_findings(findings, args.check)


if __name__ == "__main__":
    console.run(main)
