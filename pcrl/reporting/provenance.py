"""Which committed results HEAD would change: per env, stage and PPO run, what differs from what
produced them.

    python -m pcrl.reporting.provenance              # every env: current, stale or unknown, and why
    python -m pcrl.reporting.provenance --check      # the same, exit 1 unless everything is current
    python -m pcrl.reporting.provenance --record [ENV]   # after `dvc repro` / `dvc exp run` of ENV
    python -m pcrl.reporting.provenance --restamp        # every current record: the code is HEAD's

``--record ENV`` writes ``metrics/<ENV>/provenance.json`` from the workspace that just ran ENV's
pipeline (``make repro`` and ``make paper`` do it): for every stage of ``dvc.yaml`` its command,
the digest of every code file it depends on, the values of the params it declares and the digest
of every committed file it wrote; for every PPO run its key (from the runs' receipts), the files
its code executes (:func:`pcrl.rl.receipts.run_modules`) and the settings it read; and the commit
it ran on. The check recomputes the same from HEAD's files and ``params.yaml`` and names what
differs: a code file, a param key, a committed output edited or missing. A stage whose upstream
stage is stale is stale too (its inputs would change).

A record's ``code`` names a commit whose files are, byte for byte, the ones its stages and runs
executed: the commit it ran on when written; HEAD's after ``--restamp`` (``make paper`` runs it
last), which checks that every stage and run of the env is current and that no file the record
lists is edited since HEAD. Envs re-run over several sessions, at several commits, so can name
one commit whose code produced all of them; ``commit`` keeps where each ran.
"""

from __future__ import annotations

import argparse
import copy
import functools
import json
import subprocess
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pcrl.atomic import write_json
from pcrl.codebase import PACKAGES, ROOT, digest, transitive_files
from pcrl.config import PpoConfig
from pcrl.errors import DataError, PipelineError, first_line
from pcrl.params import Params, load_params
from pcrl.registry_code import registry_modules, registry_of
from pcrl.reporting import console
from pcrl.rl.ppo import RunSpec
from pcrl.rl.receipts import read_receipt, run_modules
from pcrl.rl.rewards import NEEDS_CLUSTERS, NEEDS_ONLINE
from pcrl.rl.sweep import Inputs, run_spec

INPUT_FILES = {
    "cpc": "models/{env}/cpc.pt",
    "walker": "models/{env}/walker",
    "clusters": "models/{env}/clusters.json",
    "walks": "data/{env}/trajectories.parquet",
}
"""The files a run may read, as train_ppo's command names them."""
RECORD = "provenance.json"
"""In each ``metrics/<env>/`` folder."""
SHORT = 16
"""Hex digits kept of each file digest (enough to tell versions apart)."""


def closure(modules: str | list[str] | tuple[str, ...], root: Path = ROOT, discover: bool = True) -> set[str]:
    """:func:`pcrl.codebase.transitive_files`, remembered while the project files under ``root``
    hold the same bytes (a check asks for the same closures once per env and stage)."""
    names = (modules,) if isinstance(modules, str) else tuple(modules)
    return set(_closure(names, root, discover, _code_stamp(root)))


@functools.lru_cache(maxsize=256)
def _closure(modules: tuple[str, ...], root: Path, discover: bool, stamp: str) -> frozenset[str]:
    return frozenset(transitive_files(modules, root, discover))


def _code_stamp(root: Path) -> str:
    """One digest over the path and bytes of every project file under ``root``."""
    files = sorted(p for package in PACKAGES for p in (root / package).rglob("*.py"))
    return digest(b"".join(str(p).encode() + b"\0" + digest(p.read_bytes()).encode() for p in files))


def read_yaml(path: Path) -> Any:
    """``path`` parsed as YAML (a copy: callers may change it), parsed once per distinct text."""
    return copy.deepcopy(_parse_yaml(path.read_text()))


@functools.lru_cache(maxsize=16)
def _parse_yaml(text: str) -> Any:
    return yaml.safe_load(text)


@dataclass(frozen=True)
class Finding:
    env: str
    what: str
    """``stage <name>`` or ``run <scheme>@<seeds>``."""
    state: str
    """``current``, ``stale`` or ``unknown``."""
    why: str = ""


# What the pipeline declares ---------------------------------------------------------------------
def stages(root: Path = ROOT) -> dict[str, dict[str, Any]]:
    """``dvc.yaml``'s stages as one env's: each is a ``foreach`` over the one env ``params.yaml``
    sets (so that ``dvc.lock`` keeps an entry per env: ``collect@umaze``), read as its ``do`` body
    with ``${item}`` written ``${env}``."""
    text = (root / "dvc.yaml").read_text().replace("${item}", "${env}")
    return {name: stage.get("do", stage) for name, stage in copy.deepcopy(_parse_yaml(text))["stages"].items()}


def result_stages(root: Path = ROOT) -> dict[str, dict[str, Any]]:
    """The stages whose outputs are results: all but those DVC runs every time (``always_changed``:
    check_params, whose outputs say only that the params are valid and which files the env's kind
    and schemes execute, and this check reads those files itself, :func:`code_files`)."""
    return {name: stage for name, stage in stages(root).items() if not stage.get("always_changed")}


def _paths(entries: list[Any], env: str) -> list[str]:
    """DVC's deps / outs list (strings or one-key mappings) with ``${env}`` filled in."""
    names = [next(iter(e)) if isinstance(e, dict) else e for e in entries]
    return [n.replace("${env}", env) for n in names]


def code_files(deps: list[str], env: str, cfg: Any, root: Path = ROOT) -> list[str]:
    """The ``.py`` files a stage's code deps name (a folder stands for every file in it; the env's
    ``code/kind.json`` and ``code/schemes.json`` for the files its kind and schemes execute)."""
    out = set()
    for dep in deps:
        if registry := registry_of(dep, env):
            out.update(closure(registry_modules(registry, cfg), root, discover=False))
        elif dep.split("/")[0] in PACKAGES:
            path = root / dep
            files = path.rglob("*.py") if path.is_dir() else [path]
            out.update(f.relative_to(root).as_posix() for f in files if "__pycache__" not in f.parts)
    return sorted(out)


def param_values(keys: list[str], env: str, raw: dict[str, Any]) -> dict[str, Any]:
    """The values of the declared params keys (``envs.${env}.cpc``) in ``raw`` (params.yaml). The
    ``env`` key is ``env`` itself: the env a workspace is switched to says nothing about another's."""
    out: dict[str, Any] = {}
    for key in keys:
        if key == "env":
            out[key] = env
            continue
        key = key.replace("${env}", env)
        node: Any = raw
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        out[key] = node
    return out


def committed_outputs(outs: list[str], root: Path = ROOT) -> dict[str, str]:
    """The digest of every file under the stage's ``metrics/`` outputs (the committed ones)."""
    files: dict[str, str] = {}
    for out in outs:
        if not out.startswith("metrics/"):
            continue
        path = root / out
        for f in sorted(path.rglob("*")) if path.is_dir() else [path]:
            if f.is_file():
                files[f.relative_to(root).as_posix()] = file_digest(f)
    return files


def file_digest(path: Path) -> str:
    return digest(path.read_bytes())[:SHORT]


def upstream(declared: dict[str, dict[str, Any]], env: str) -> dict[str, set[str]]:
    """For each stage, the stages whose outputs it depends on."""
    outs = {name: _paths(s.get("outs", []), env) for name, s in declared.items()}
    return {
        name: {
            other for other, paths in outs.items() if other != name
            for dep in _paths(s.get("deps", []), env) for p in paths if dep == p or dep.startswith(p + "/")
        }
        for name, s in declared.items()
    }  # fmt: skip


def run_settings(spec: RunSpec) -> dict[str, Any]:
    """What a run reads of the params (its key's settings)."""
    ppo = {k: v for k, v in spec.ppo.recorded().items() if k != "schemes"}
    settings = {"kind": spec.env.kind, "task": spec.env.task.model_dump(), "ppo": ppo}
    if spec.scheme in NEEDS_ONLINE:
        settings["online"] = {"cpc": spec.env.cpc.model_dump(), "online": spec.env.online.model_dump()}
    return settings


# Recording --------------------------------------------------------------------------------------
def record(env: str, root: Path = ROOT, models: Path | None = None, params: Params | None = None) -> dict[str, Any]:
    """What produced ``env``'s committed results, read off the workspace that just ran them."""
    raw = read_yaml(root / "params.yaml")
    params = params if params is not None else load_params(root / "params.yaml")
    if env not in params.envs:
        raise DataError(f"--record {env}: no such env in params.yaml (known: {', '.join(params.envs)})")
    cfg = params.envs[env]
    declared = result_stages(root)
    files: dict[str, str] = {}
    out: dict[str, Any] = {"env": env, "commit": None, "machine": machine(), "stages": {}, "runs": {},
                           "files": files}  # fmt: skip
    for name, stage in declared.items():
        code = code_files(_paths(stage.get("deps", []), env), env, cfg, root)
        files.update({f: file_digest(root / f) for f in code})
        out["stages"][name] = {
            "cmd": stage["cmd"].replace("${env}", env),
            "code": code,
            "params": param_values(stage.get("params", []), env, raw),
            "outs": committed_outputs(_paths(stage.get("outs", []), env), root),
        }
    models = models if models is not None else root / "models" / env / "ppo"
    for scheme in cfg.ppo.schemes:
        spec = RunSpec(cfg, cfg.ppo, scheme, 0)
        run_files = sorted(closure(run_modules(spec), root, discover=False))
        files.update({f: file_digest(root / f) for f in run_files})
        keys = {}
        for seed in params.seeds:
            entry = read_receipt(models / f"seed{seed}").get(scheme)
            keys[str(seed)] = entry.key if entry is not None else None
        out["runs"][scheme] = {"code": run_files, "settings": run_settings(spec), "keys": keys}
    out["files"] = dict(sorted(files.items()))
    out["commit"] = commit(root, files=list(out["files"]))  # an edit to a file no run executes is no +dirty
    out["code"] = out["commit"]
    return out


def machine() -> dict[str, Any]:
    """The CPU the results were computed on and the kernels in effect: with the pinned path
    (:mod:`pcrl.kernels`) any x86-64 CPU computes the same bytes; without it, only one of the type."""
    from pcrl.reporting.machine import cpu, in_effect

    effect = in_effect()
    return {"cpu": cpu(), "torch_cpu_capability": effect["torch"], "kernels": effect}


def commit(root: Path, extra: tuple[str, ...] = (), files: Sequence[str] | None = None) -> str:
    """HEAD's commit, with ``+dirty`` when tracked code files (and the ``extra`` folders'; only
    ``files``, if given: the ones a record lists) or ``params.yaml`` differ from it
    (``params.yaml``'s ``env`` aside: recording another env's pipeline sets it)."""
    code_paths = [*PACKAGES, *extra] if files is None else [*files, *extra]
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True)
        code = subprocess.run(["git", "status", "--porcelain", "--", *code_paths, "dvc.yaml"],
                              cwd=root, capture_output=True, text=True, check=True)  # fmt: skip
        committed = subprocess.run(["git", "show", "HEAD:params.yaml"], cwd=root, capture_output=True, text=True)
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    texts = (committed.stdout, (root / "params.yaml").read_text())
    old_params, params = ({**(_parse_yaml(text) or {}), "env": None} for text in texts)
    dirty = code.stdout.strip() or committed.returncode != 0 or old_params != params
    return head.stdout.strip() + ("+dirty" if dirty else "")


SAME = ("stages", "runs", "files")
"""What a record says about the results; its ``commit`` and ``machine`` say where they were made."""


def write_record(path: Path, new: dict[str, Any]) -> bool:
    """Writes ``new`` at ``path`` unless the record there already says the same of the stages, runs
    and files (a re-run that reproduced the committed bytes, in a clone or on another CPU): it keeps
    the commit and machine that first produced them, so that ``make repro`` leaves ``git status``
    clean. Returns whether it wrote."""
    old = read_record(path)
    if old is not None and all(old.get(key) == new[key] for key in SAME):
        return False
    write_json(path, new)
    return True


def restamp(env: str, root: Path = ROOT, params: Params | None = None) -> str | None:
    """Sets the ``code`` of ``env``'s record to HEAD's commit when every stage and run of it is
    current and no file it lists is edited since HEAD; returns the commit it now names (None: no
    record, or not current: left as it was)."""
    path = root / "metrics" / env / RECORD
    kept = read_record(path)
    if kept is None or any(f.state != "current" for f in check(env, root, params)):
        return None
    head = commit(root, files=list(kept["files"]))
    if head == "unknown" or head.endswith("+dirty"):
        return None
    if kept.get("code") != head:
        write_json(path, {**kept, "code": head})
    return head


# Checking ---------------------------------------------------------------------------------------
def read_record(path: Path) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        if not all(isinstance(data.get(k), dict) for k in ("stages", "runs", "files")):
            raise ValueError("expected stages, runs and files")
        for part in ("stages", "runs"):
            if wrong := next((k for k, v in data[part].items() if not isinstance(v, dict)), None):
                raise ValueError(f"{part}.{wrong} is no mapping")
        if not isinstance(data.get("code", ""), str):
            raise ValueError("code is no commit")
        return data
    except (ValueError, AttributeError, RecursionError) as err:
        raise DataError(f"{path}: not a provenance record ({first_line(err)}); run --record again") from None


def check(env: str, root: Path = ROOT, params: Params | None = None) -> list[Finding]:
    """Per stage and run of ``env``: is what produced its committed files what HEAD would run?

    Raises:
        DataError: the env's record is damaged (names it).
    """
    try:
        return _check(env, root, params)
    except (KeyError, TypeError, AttributeError) as err:  # a record whose parts have the wrong shape
        path = root / "metrics" / env / RECORD
        raise DataError(f"{path}: not a provenance record ({type(err).__name__}: {first_line(err)}); "
                        "run --record again") from None  # fmt: skip


def _check(env: str, root: Path, params: Params | None) -> list[Finding]:
    params = params if params is not None else load_params(root / "params.yaml")
    recorded = read_record(root / "metrics" / env / RECORD)
    if recorded is None:
        return [Finding(env, "all stages", "unknown", f"no metrics/{env}/{RECORD}; {_params_of_summary(env, root)}")]
    now = record(env, root, models=Path("/nonexistent"), params=params)  # HEAD's side; run keys: the record's
    findings, stale = [], set()
    declared = result_stages(root)
    above = upstream(declared, env)
    for name in _in_dag_order(declared, above):
        was, will = recorded["stages"].get(name), now["stages"][name]
        why = _stage_differences(was, will, recorded["files"], now["files"], root)
        late = sorted(above[name] & stale)
        if late and not why:
            why = [f"upstream stage {', '.join(late)} is stale"]
        if why:
            stale.add(name)
        findings.append(Finding(env, f"stage {name}", "stale" if why else "current", "; ".join(why)))
    producers = {path: name for name, stage in declared.items() for path in _paths(stage.get("outs", []), env)}
    cfg = params.envs[env]
    for scheme, will in now["runs"].items():
        was = recorded["runs"].get(scheme)
        why = _run_differences(was, will, recorded["files"], now["files"])
        seeds = sorted(will["keys"], key=int)
        missing = [s for s in seeds if was is None or (was.get("keys") or {}).get(s) is None]
        if missing and was is not None:
            why.append(f"no recorded run for seed {', '.join(missing)}")
        inputs = {name: path.format(env=env) for name, path in INPUT_FILES.items()}
        spec = run_spec(cfg, scheme, 0, Inputs(None, *(Path(inputs[n]) for n in ("cpc", "walker", "walks"))), False)
        reads = [inputs[name] for name in ("cpc", "walker", "walks") if getattr(spec, name) is not None]
        reads += [inputs["clusters"]] if scheme in NEEDS_CLUSTERS else []
        late = sorted({producers[f] for f in reads if f in producers} & stale)
        if late and not why:
            why = [f"it reads the outputs of stale stage {', '.join(late)}"]
        findings.append(Finding(env, f"run {scheme}@{','.join(seeds)}", "stale" if why else "current", "; ".join(why)))
    return findings


def _params_of_summary(env: str, root: Path) -> str:
    """What can be said without a record: the env block its summary.json was made with against HEAD's."""
    path = root / "metrics" / env / "summary.json"
    if not path.is_file():
        return "no results either"
    try:
        summary = json.loads(path.read_text())
        used, seeds = summary["params"], summary.get("seeds")
    except (ValueError, KeyError, TypeError):
        return f"{path.relative_to(root)} is unreadable"
    raw = read_yaml(root / "params.yaml")
    block = raw["envs"][env]
    for ppo in (used.get("ppo") or {}, block.get("ppo") or {}):  # where runs execute is not recorded
        for key in PpoConfig.EXECUTION:
            ppo.pop(key, None)
    changed = sorted(_changed_keys(used, block)) + ([] if seeds is None or seeds == raw.get("seeds") else ["seeds"])
    if not changed:
        return "its summary.json was made with HEAD's params for this env; the code it ran is not known"
    return f"its summary.json was made with other params: {_few(changed, 6)}"


def _changed_keys(old: Any, new: Any, prefix: str = "") -> Iterator[str]:
    """Dotted keys whose values differ, two levels deep."""
    if isinstance(old, dict) and isinstance(new, dict) and prefix.count(".") < 2:
        for key in sorted(set(old) | set(new)):
            yield from _changed_keys(old.get(key), new.get(key), f"{prefix}{key}.")
    elif old != new:
        yield prefix.rstrip(".")


def _in_dag_order(declared: dict[str, Any], above: dict[str, set[str]]) -> Iterator[str]:
    done: set[str] = set()
    while len(done) < len(declared):
        for name in declared:
            if name not in done and above[name] <= done:
                done.add(name)
                yield name


def _stage_differences(
    was: dict[str, Any] | None, will: dict[str, Any], old_files: dict[str, str], new_files: dict[str, str], root: Path
) -> list[str]:
    if was is None:
        return ["not in the record (a new stage)"]
    why = []
    if was.get("cmd") != will["cmd"]:
        why.append("its command changed")
    why += _code_differences(was.get("code", []), will["code"], old_files, new_files)
    changed = sorted(k for k in set(was.get("params", {})) | set(will["params"])
                     if was.get("params", {}).get(k) != will["params"].get(k))  # fmt: skip
    if changed:
        why.append(f"params {', '.join(changed)}")
    outs = was.get("outs", {})
    edited = sorted(f for f, d in outs.items() if not (root / f).is_file() or file_digest(root / f) != d)
    extra = sorted(set(will["outs"]) - set(outs))
    if edited:
        why.append(f"committed outputs differ from what it wrote: {_few(edited)}")
    if extra:
        why.append(f"committed outputs it did not write: {_few(extra)}")
    return why


def _run_differences(
    was: dict[str, Any] | None, will: dict[str, Any], old_files: dict[str, str], new_files: dict[str, str]
) -> list[str]:
    if was is None:
        return ["not in the record (a new scheme)"]
    why = _code_differences(was.get("code", []), will["code"], old_files, new_files)
    old, new = was.get("settings", {}), will["settings"]
    if old != new:
        keys = sorted(k for k in {*old.get("ppo", {}), *new["ppo"]} if old.get("ppo", {}).get(k) != new["ppo"].get(k))
        what = [f"ppo.{k}" for k in keys] + ([] if old.get("task") == new["task"] else ["task"])
        what += [] if old.get("online") == new.get("online") else ["cpc or online"]
        why.append(f"settings {', '.join(what) or 'kind'}")
    return why


def _code_differences(
    old: list[str], new: list[str], old_files: dict[str, str], new_files: dict[str, str]
) -> list[str]:
    """A file it executes now that changed or that it did not execute then. A file it no longer
    executes is no difference by itself: what stopped importing it changed too, or only the deps
    were narrowed (a registry's other modules, which it imported without running them)."""
    changed = sorted(f for f in set(old) & set(new) if old_files.get(f) != new_files.get(f))
    added = sorted(set(new) - set(old))
    why = []
    if changed:
        why.append(f"code {_few(changed)}")
    if added:
        why.append(f"imports changed ({_few(['+' + f for f in added])})")
    return why


def _few(names: list[str], n: int = 3) -> str:
    return ", ".join(names[:n]) + (f" and {len(names) - n} more" if len(names) > n else "")


def table(findings: list[Finding]) -> str:
    width = max(len(f.what) for f in findings)
    envs = max(len(f.env) for f in findings)
    return "\n".join(f"{f.env:<{envs}}  {f.what:<{width}}  {f.state:<7}  {f.why}".rstrip() for f in findings)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("envs", nargs="*", help="envs to check (default: every env of params.yaml)")
    p.add_argument("--record", metavar="ENV", nargs="?", const="", default=None,
                   help="write metrics/ENV/provenance.json from this workspace (ENV: params.yaml's env by default)")
    p.add_argument("--restamp", action="store_true",
                   help="name HEAD as the code of every current record whose files HEAD holds unedited")  # fmt: skip
    p.add_argument("--check", action="store_true", help="exit 1 unless every stage and run is current")
    p.add_argument("--stale-envs", action="store_true",
                   help="print only the envs (given, or all) not current, for `make paper`")  # fmt: skip
    args = p.parse_args(argv)
    try:
        if args.record is not None:
            env = args.record or load_params(ROOT / "params.yaml").env
            path = ROOT / "metrics" / env / RECORD
            kept = read_record(path) or {}
            if write_record(path, record(env)):
                print(f"provenance: wrote {path.relative_to(ROOT)}")
            else:
                made = f"commit {kept.get('commit')}, {(kept.get('machine') or {}).get('cpu')}"
                print(f"provenance: {path.relative_to(ROOT)} already records this code, params and outputs ({made})")
            return 0
        params = load_params(ROOT / "params.yaml")
        unknown = [env for env in args.envs if env not in params.envs]
        if unknown:
            raise DataError(f"no env {', '.join(unknown)} in params.yaml (known: {', '.join(params.envs)})")
        if args.restamp:
            for env in args.envs or params.envs:
                code = restamp(env, ROOT, params)
                said = f"code {code[:12]}" if code else "not current, or its files edited: left as it was"
                print(f"provenance: {env}: {said}")
            return 0
        findings = [f for env in args.envs or params.envs for f in check(env, ROOT, params)]
    except PipelineError as err:
        print(f"provenance: error: {err}", file=sys.stderr)
        return 1
    if args.stale_envs:
        envs = list(dict.fromkeys(f.env for f in findings))
        late = [env for env in envs if any(f.env == env and f.state != "current" for f in findings)]
        print(f"provenance: {len(envs) - len(late)} of {len(envs)} envs current; not yet: {', '.join(late) or 'none'}",
              file=sys.stderr)  # fmt: skip
        print(" ".join(late))
        return 0
    return print_findings(findings, args.check)


def print_findings(findings: list[Finding], check_all: bool) -> int:
    """Prints the findings' table and count; the exit code: 1 with ``check_all`` unless all are current."""
    print(table(findings))
    stale = [f for f in findings if f.state != "current"]
    print(f"\n{len(findings) - len(stale)} current, {len(stale)} stale or unknown")
    return 1 if check_all and stale else 0


if __name__ == "__main__":
    console.run(main)
