"""The named sections (``pcrl.reporting.sections``): a note for missing metrics, and the marked
regions of a markdown file filled and checked."""

from pathlib import Path

from pcrl.reporting.sections import fill, problems, section


def test_missing_metrics_make_a_note_not_an_error(tmp_path):
    assert section("textures", tmp_path).startswith("_Not run: `")


def test_fill_replaces_known_sections_only():
    two = "<!-- report:two -->\nkept\n<!-- /report:two -->\n"
    out = fill(f"a\n<!-- report:one -->\nold\n<!-- /report:one -->\n{two}", {"one": "| new |"})
    assert out == f"a\n<!-- report:one -->\n| new |\n<!-- /report:one -->\n{two}"
    assert problems(Path("f.md"), out, {"one": "| new |", "two": "kept"}) == []
