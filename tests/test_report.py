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
