"""docs/parameters.md is the registry's schema, regenerated: the page cannot drift from the code."""

from pathlib import Path

from controllers.registry import parameters_markdown

DOC = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"


def test_the_parameters_page_matches_the_schemas():
    assert DOC.read_text() == parameters_markdown(), (
        "docs/parameters.md is stale: run `python -m controllers.registry > docs/parameters.md`")
