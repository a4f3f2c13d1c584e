"""dvc.yaml against the code: every stage depends on exactly the project modules it imports, and
every value that changes results is spelled out in params.yaml. (What each stage *reads* of the
params is checked against its ``params:`` by ``test_pipeline_switch``, from a traced run.)"""

import re
import subprocess
from pathlib import Path

import pytest
import yaml
from conftest import ROOT
from pydantic import BaseModel

from pcrl.codebase import PACKAGES, transitive_files
from pcrl.params import load_params
from pcrl.registry_code import CODE, registry_files, registry_record
from pcrl.reporting import provenance
from pcrl.rl.rewards import SCHEMES

PROJECT = PACKAGES


def declared_code_deps(deps: list[str], root: Path = ROOT) -> set[str]:
    """The ``.py`` files a stage's code deps name (a folder stands for every file in it)."""
    out = set()
    for dep in deps:
        if dep.split("/")[0] not in PROJECT:
            continue
        path = root / dep
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        out.update(f.relative_to(root).as_posix() for f in files)
    return out


def stages(dvc_yaml: Path = ROOT / "dvc.yaml") -> dict[str, dict]:
    return provenance.stages(dvc_yaml.parent)


def declared_params(dvc_yaml: Path = ROOT / "dvc.yaml") -> dict[str, list[str]]:
    return {name: stage.get("params", []) for name, stage in stages(dvc_yaml).items()}


def _templated(key: str) -> str:
    return re.sub(r"^envs\.[^.]+", "envs.${env}", key)


def uncovered_reads(reads: set[str], declared: list[str]) -> list[str]:
    """Keys read that no declared param covers (``envs.${env}.cpc`` covers ``envs.umaze.cpc.epochs``)."""
    return sorted(
        key for key in map(_templated, reads) if not any(key == d or key.startswith(f"{d}.") for d in declared)
    )


def unused_params(reads: set[str], declared: list[str]) -> list[str]:
    """Declared params of which nothing was read."""
    keys = set(map(_templated, reads))
    return [d for d in declared if not any(k == d or k.startswith(f"{d}.") or d.startswith(f"{k}.") for k in keys)]


@pytest.mark.parametrize("stage", sorted(stages()))
def test_stage_depends_on_exactly_the_modules_it_imports(stage):
    """Its code deps are the files it imports, the registries' discovered modules aside; those it
    reaches through its env's ``code/kind.json`` and ``code/schemes.json`` (pcrl/registry_code.py),
    and nothing it imports is left to neither. A stage DVC runs every time lists no code."""
    declared = stages()[stage]
    module = re.search(r"python -m (stages\.\w+)", declared["cmd"]).group(1)
    code = declared_code_deps(declared.get("deps", []))
    if declared.get("always_changed"):
        assert code == set()
        return
    imported = transitive_files(module, discover=False)
    assert sorted(imported - code) == [], "imported but not a dep"
    assert sorted(code - imported) == [], "a dep it never imports"
    registries = {name for name in CODE if CODE[name].replace("{env}", "${env}") in declared["deps"]}
    assert registries == {name for name, init in REGISTRIES.items() if init in imported}
    reached = set().union(*(registry_closure(name) for name in registries))
    assert sorted(transitive_files(module) - imported - reached) == [], "imported through a registry, no dep"


REGISTRIES = {"kind": "pcrl/envs/__init__.py", "schemes": "pcrl/rl/rewards/__init__.py"}
"""The registry each of an env's code files stands for, by the package that discovers its modules."""


def registry_closure(registry: str) -> set[str]:
    """What the modules the registry discovers (every module of its package) execute."""
    package = (ROOT / REGISTRIES[registry]).parent
    files = [f.relative_to(ROOT) for f in sorted(package.glob("*.py")) if f.name != "__init__.py"]
    modules = [".".join(f.with_suffix("").parts) for f in files]
    return transitive_files(modules, discover=False)


@pytest.mark.parametrize("env", sorted(load_params(ROOT / "params.yaml").envs))
def test_an_envs_code_files_list_its_kind_and_schemes_and_not_the_others(env):
    """What its own kind's and schemes' modules execute (discover=False: not the modules a registry
    finds besides), with each of those modules' own file."""
    cfg = load_params(ROOT / "params.yaml").envs[env]
    module = {
        "kind": [f"pcrl.envs.{cfg.kind}"],  # each shipped kind's module bears its name
        "schemes": [SCHEMES[s].build.__module__ for s in cfg.ppo.schemes],
    }
    for registry, own in module.items():
        files = registry_files(registry, cfg)
        assert files == sorted(transitive_files(own, discover=False))
        assert {f"{m.replace('.', '/')}.py" for m in own} <= set(files)
        assert (
            registry_record(registry, cfg)["modules"] == own
            and sorted(registry_record(registry, cfg)["files"]) == files
        )


def test_import_walk_follows_function_level_and_package_imports(tmp_path):
    (tmp_path / "stages").mkdir()
    (tmp_path / "pcrl" / "sub").mkdir(parents=True)
    for name in ("pcrl/__init__.py", "pcrl/sub/__init__.py", "stages/__init__.py", "pcrl/unused.py"):
        (tmp_path / name).write_text("")
    (tmp_path / "pcrl" / "sub" / "deep.py").write_text("from . import sibling\n")
    (tmp_path / "pcrl" / "sub" / "sibling.py").write_text("")
    (tmp_path / "stages" / "s.py").write_text("import numpy\ndef f():\n    from pcrl.sub import deep\n")
    assert transitive_files("stages.s", tmp_path) == {
        "stages/__init__.py",
        "stages/s.py",
        "pcrl/__init__.py",
        "pcrl/sub/__init__.py",
        "pcrl/sub/deep.py",
        "pcrl/sub/sibling.py",
    }


def test_coverage_rules_catch_an_omission_and_a_superfluous_param():
    reads = {"envs.umaze.cpc.epochs", "envs.umaze.seed", "seeds"}
    assert uncovered_reads(reads, ["envs.${env}.cpc", "seeds"]) == ["envs.${env}.seed"]
    assert unused_params(reads, ["envs.${env}.cpc", "envs.${env}.seed", "seeds", "envs.${env}.ppo"]) == [
        "envs.${env}.ppo"
    ]
    assert unused_params({"envs.umaze.ppo"}, ["envs.${env}.ppo.schemes"]) == []  # read whole: used


def _missing(model: BaseModel, raw: dict, key: str) -> list[str]:
    out = []
    for name in type(model).model_fields:
        value = getattr(model, name)
        if not isinstance(raw, dict) or name not in raw:
            out.append(f"{key}.{name}")
        elif isinstance(value, BaseModel):
            out += _missing(value, raw[name], f"{key}.{name}")
    return out


def test_every_value_is_spelled_out_in_params_yaml():
    """No silent defaults: a default in pcrl/config.py that an env block leaves out would change
    results without any params change DVC could see."""
    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    params = load_params(ROOT / "params.yaml")
    missing = [key for env, block in params.envs.items() for key in _missing(block, raw["envs"][env], f"envs.{env}")]
    assert missing == []


def test_every_uncached_output_of_an_env_with_committed_results_is_committed():
    """``dvc exp run -S env=<env>`` on a clone leaves no untracked file: DVC keeps a ``cache: false``
    output in git's hands, so it is committed for every env whose results are."""
    tracked = set(subprocess.run(["git", "ls-files", "metrics"], cwd=ROOT, capture_output=True, text=True,
                                 check=True).stdout.split())  # fmt: skip
    envs = sorted(path.split("/")[1] for path in tracked if path.endswith("/summary.json") and path.count("/") == 2)
    assert "umaze" in envs and "antmaze" in envs
    missing = []
    for name, stage in stages().items():
        for kind in ("outs", "metrics", "plots"):
            for out in stage.get(kind) or []:
                path, options = next(iter(out.items())) if isinstance(out, dict) else (out, {})
                if (options or {}).get("cache", True) is False:
                    for env in envs:
                        target = path.replace("${env}", env)
                        if not any(t == target or t.startswith(f"{target}/") for t in tracked):
                            missing.append(f"{name}: {target}")
    assert missing == []


def test_the_walker_stage_runs_no_env_kind():
    """A change to another kind's code (or a new kind) must not retrain AntMaze's walker."""
    deps = declared_code_deps(stages()["train_walker"]["deps"])
    assert "pcrl/walker.py" in deps and not any(d.startswith(("pcrl/envs", "pcrl/params.py")) for d in deps)


def test_the_walker_stage_reads_its_block_and_names_a_bad_key(tmp_path):
    from pcrl.errors import ConfigError
    from stages.train_walker import load_walker_params

    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    raw["env"] = "antmaze"
    walker = load_walker_params(write(tmp_path, raw)).active.walker
    assert walker.timesteps == raw["envs"]["antmaze"]["walker"]["timesteps"]
    raw["envs"]["antmaze"]["walker"]["timesteps"] = "many"
    with pytest.raises(ConfigError, match=r"params.yaml: envs\.antmaze\.walker\.timesteps: "):
        load_walker_params(write(tmp_path, raw))


def write(folder: Path, raw: dict) -> Path:
    (folder / "params.yaml").write_text(yaml.safe_dump(raw))
    return folder / "params.yaml"
