"""The command line (``pcrl.reporting.report``): every section between its markers, ``--section``
alone, ``--write`` naming the files it filled. (``--check``: tests/test_docs.py.)"""

from pcrl.reporting.report import main
from pcrl.reporting.sections import BLOCK, SECTIONS, block, section


def test_the_report_prints_every_section_between_its_markers(tmp_path, capsys):
    main(["--metrics", str(tmp_path)])
    out = capsys.readouterr().out
    assert [m["name"] for m in BLOCK.finditer(out)] == list(SECTIONS)
    assert out.startswith(f"## verdicts\n\n{block('verdicts', section('verdicts', tmp_path))}\n\n## gridworld\n")


def test_a_section_prints_alone_without_its_markers(tmp_path, capsys):
    main(["--metrics", str(tmp_path), "--section", "textures", "--section", "cpc"])
    assert capsys.readouterr().out == f"{section('textures', tmp_path)}\n\n{section('cpc', tmp_path)}\n"


def test_write_fills_the_files_and_names_those_it_changed(tmp_path, capsys):
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- report:cpc -->\nold\n<!-- /report:cpc -->\n")
    main(["--metrics", str(tmp_path), "--write", str(doc)])
    assert capsys.readouterr().out == f"wrote {doc}\n"
    assert doc.read_text() == block("cpc", section("cpc", tmp_path)) + "\n"


def _metrics_copy(tmp_path):
    import shutil

    from conftest import ROOT

    folder = tmp_path / "metrics"
    shutil.copytree(ROOT / "metrics", folder, ignore=shutil.ignore_patterns("ppo", "figures", "texture", "diagnostics"))
    return folder, ROOT / "README.md"


import pytest  # noqa: E402


@pytest.mark.parametrize(
    ("file", "damage"),
    [("umaze/summary.json", "truncate"), ("umaze/cpc.json", "truncate"), ("serpentine/distance.json", "truncate"),
     ("umaze/summary.json", "deep"), ("umaze/summary.json", "shape")],
)  # fmt: skip
def test_the_report_on_a_damaged_metrics_file_is_one_line(tmp_path, capsys, file, damage):
    """``report --check`` reads the committed metrics; a damaged one is one error line, exit 1."""
    import json

    folder, readme = _metrics_copy(tmp_path)
    path = folder / file
    text = path.read_text()
    if damage == "truncate":
        path.write_text(text[: len(text) // 2])
    elif damage == "deep":
        path.write_text("[" * 100_000 + "]" * 100_000)
    else:
        path.write_text(json.dumps({"schemes": ["sparse"]}))
    with pytest.raises(SystemExit) as exit_:
        main(["--metrics", str(folder), "--check", str(readme), *map(str, sorted(readme.parent.glob("docs/*.md")))])
    assert exit_.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("report: error: "), err
    assert str(path) in err[0] or ("section" in err[0] and damage == "shape"), err[0]
