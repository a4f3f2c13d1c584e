"""One line on where the committed results come from: the commits and CPUs each env's pipeline ran
on (``metrics/<env>/provenance.json``) and whether HEAD's code and params are still what produced
them (:func:`pcrl.reporting.provenance.check`)."""

from __future__ import annotations

import errno
from collections.abc import Mapping, Sequence
from pathlib import Path

from pcrl import kernels
from pcrl.params import load_params
from pcrl.reporting.provenance import RECORD, Finding, check, read_record

SHORT_COMMIT = 7


def provenance_line(folder: Path) -> str:
    """The line for the metrics folder ``folder`` of the repository around it."""
    root = folder.parent
    if not (root / "params.yaml").is_file():  # a metrics folder outside a checkout: the section's note
        raise FileNotFoundError(errno.ENOENT, "no params.yaml beside the metrics", str(root / "params.yaml"))
    params = load_params(root / "params.yaml")
    findings = {env: check(env, root, params) for env in params.envs}
    commits, cpus, codes = {}, {}, {}
    for env in params.envs:
        record = read_record(folder / env / RECORD)
        commits[env] = record.get("commit", "unknown") if record is not None else None
        cpus[env] = cpu_label(record.get("machine") or {}) if record is not None else None
        codes[env] = record.get("code") if record is not None else None
    return summarise(findings, commits, cpus, codes)


PINNED_LABEL = "pinned kernels"


def cpu_label(machine: Mapping) -> str | None:
    """The CPU a record names, with ``pinned kernels`` when every switch of :mod:`pcrl.kernels`
    was at its pinned value in the run (the bytes of any x86-64 CPU), else the CPU alone."""
    cpu, effect = machine.get("cpu"), machine.get("kernels") or {}
    pinned = not effect.get("native", True) and effect.get("environment") == kernels.PINNED
    return f"{cpu}, {PINNED_LABEL}" if cpu is not None and pinned else cpu


def summarise(
    findings: Mapping[str, Sequence[Finding]],
    commits: Mapping[str, str | None],
    cpus: Mapping[str, str | None] | None = None,
    codes: Mapping[str, str | None] | None = None,
) -> str:
    """``findings``, the commit each env's record ran on (None: no record) and, if given, the CPU
    it names (None: a record from before records named one) and the commit whose code it names
    (``--restamp``; None: a record from before records named one), as one line."""
    current = [env for env, found in findings.items() if all(f.state == "current" for f in found)]
    ran_on = list(dict.fromkeys(_short(c) for env, c in commits.items() if env in current and c is not None))
    code = {(codes or {}).get(env) for env in current}
    line = (
        f"**{len(current)} of {len(findings)} envs** have committed results that this HEAD's code and params "
        f"reproduce (every stage and PPO run current: `make provenance`)"
    )
    if current and len(code) == 1 and None not in code and len(ran_on) > 1:  # one code version, several sessions
        line += f"; they ran on the code of commit `{_short(code.pop())}` (every file they execute, byte for byte)"
    elif ran_on:
        named = ", ".join(f"`{c}`" for c in ran_on)
        # current: every file a record lists has HEAD's bytes, so records of several commits ran one code version
        line += f"; they ran on commit {named}" if len(ran_on) == 1 else (
            f"; they ran on one code version, this HEAD's (each file they execute byte for byte), at commits {named}"
        )
        if any(c.endswith("+dirty") for c in ran_on):
            line += " (`+dirty`: with uncommitted edits; the check compares every code file and param by digest)"
    if ran_on and cpus is not None:
        line += _on_cpus({env: cpus.get(env) for env in current if commits.get(env) is not None})
    behind = [env for env in findings if env not in current]
    for state in ("stale", "unknown"):
        envs = [env for env in behind if (commits.get(env) is None) == (state == "unknown")]
        if envs:
            line += f"; {state}: " + ", ".join(f"`{env}`" for env in envs)
    return line + "."


def _on_cpus(cpus: Mapping[str, str | None]) -> str:
    """``, on <cpu> (n envs) and <cpu> (`a`, `b`)``: the CPUs of the records, most envs first; the
    envs named where a CPU has few (the last bits of a result depend on it: docs/reproducibility.md)."""
    groups: dict[str, list[str]] = {}
    for env, cpu in cpus.items():
        groups.setdefault(cpu or "a CPU the record does not name", []).append(env)
    parts = [
        f"{cpu} ({len(envs)} envs)" if len(envs) > 3 else f"{cpu} ({', '.join(f'`{e}`' for e in envs)})"
        for cpu, envs in sorted(groups.items(), key=lambda item: -len(item[1]))
    ]
    line = ", on " + (parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1])
    if any(cpu is not None and cpu.endswith(PINNED_LABEL) for cpu in cpus.values()):
        line += " (pinned kernels: the same bytes on any x86-64 CPU; `python -m pcrl.reporting.machine` checks yours)"
    return line


def _short(commit: str) -> str:
    head, _, dirty = commit.partition("+")
    return head[:SHORT_COMMIT] + (f"+{dirty}" if dirty else "")


def studies_table(folder: Path) -> str:
    """Every committed study output (:data:`pcrl.reporting.study_provenance.STUDIES`): the command
    and commit that made each part, and whether HEAD's code, params and the env results it read
    are still what made it."""
    from pcrl.reporting.study_provenance import check_studies

    root = folder.parent
    if not (root / "params.yaml").is_file():
        raise FileNotFoundError(errno.ENOENT, "no params.yaml beside the metrics", str(root / "params.yaml"))
    rows = ["| study output | made by | on HEAD |", "|---|---|---|"]
    for finding in check_studies(root, history=False):  # the docs' text must not depend on the clone's depth
        output, _, part = finding.what.partition(" ")
        why = finding.why.removeprefix("made at ")
        made, _, rest = why.partition("; ")
        if finding.state == "unknown":
            made, rest = f"`{finding.env}`", "unknown: no record (made before studies kept one)"
        else:
            made = f"`{finding.env}` at `{_short(made)}`"
        state = {"current": "current", "stale": f"stale: {rest}", "unknown": rest}[finding.state]
        rows.append(f"| `{output.removeprefix('metrics/')}` {part} | {made} | {state} |".replace("  ", " "))
    return "\n".join(rows)
