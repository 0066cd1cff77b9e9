"""The docs keep up with the code: every command-line flag is in ``docs/cli.md``, every public name
in ``docs/api.md``, and every ``docs/...md`` the README links to exists. No rendering: the parsers
are built and walked, nothing is run."""
from __future__ import annotations

import argparse
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def _parsers():
    from radiosity.tools import cli as radiosity_cli
    from raytrace.tools import cli as raytrace_cli
    return {"raytrace": raytrace_cli._parser(), "radiosity": radiosity_cli._parser()}


def _walk(prog: str, parser: argparse.ArgumentParser):
    """(command path, option string) for every ``--`` option of ``parser`` and its subcommands."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(f"{prog} {name}", sub)
        else:
            for opt in action.option_strings:
                if opt.startswith("--"):
                    yield prog, opt


def _subcommands(prog: str, parser: argparse.ArgumentParser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield f"{prog} {name}"
                yield from _subcommands(f"{prog} {name}", sub)


def _flags():
    return sorted({pair for prog, p in _parsers().items() for pair in _walk(prog, p)})


def _sections(text: str) -> dict[str, str]:
    """``docs/cli.md`` cut at its headings: heading text (between backticks) → body."""
    out, name = {}, None
    for line in text.splitlines():
        m = re.match(r"^#{2,4}\s+`([^`]+)`", line)
        if m:
            name = m.group(1).strip()
            out[name] = ""
        elif name is not None:
            out[name] += line + "\n"
    return out


def test_every_flag_is_in_cli_md():
    text = (DOCS / "cli.md").read_text()
    sections = _sections(text)
    missing = []
    for prog, opt in _flags():
        body = sections.get(prog, text if prog in ("raytrace", "radiosity") else None)
        if body is None or not re.search(re.escape(opt) + r"(?![\w-])", body):
            missing.append(f"{prog} {opt}")
    assert not missing, "flags missing from docs/cli.md (under the command's own `heading`): " + ", ".join(missing)


def test_every_subcommand_has_a_section_in_cli_md():
    sections = _sections((DOCS / "cli.md").read_text())
    missing = [c for prog, p in _parsers().items() for c in _subcommands(prog, p) if c not in sections]
    assert not missing, "subcommands without a `heading` in docs/cli.md: " + ", ".join(missing)


@pytest.mark.parametrize("package", ["raytrace", "radiosity"])
def test_every_public_name_is_in_api_md(package):
    import importlib
    mod = importlib.import_module(package)
    text = (DOCS / "api.md").read_text()
    missing = [n for n in mod.__all__ if not re.search(rf"`{package}\.{re.escape(n)}\b", text)]
    assert not missing, f"names of {package}.__all__ missing from docs/api.md: " + ", ".join(missing)


def test_readme_doc_links_exist():
    readme = (ROOT / "README.md").read_text()
    links = set(re.findall(r"\]\(((?:\./)?docs/[^)#\s]+\.md)(?:#[^)]*)?\)", readme))
    assert links, "the README links to no docs/*.md"
    missing = sorted(link for link in links if not (ROOT / link).is_file())
    assert not missing, "README links to missing files: " + ", ".join(missing)


def test_readme_keeps_the_test_command():
    assert 'pip install ".[test]" && python -m pytest -q' in (ROOT / "README.md").read_text()


def test_relative_links_in_the_docs_resolve():
    pages = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
    broken = [f"{page.relative_to(ROOT)}: {link}" for page in pages
              for link in re.findall(r"\]\(([^)\s]+)\)", page.read_text())
              if not link.startswith(("http://", "https://", "#", "mailto:"))
              and not (page.parent / link.split("#")[0]).exists()]
    assert not broken, "broken links: " + ", ".join(broken)


def test_paths_named_in_the_docs_exist():
    """Every `raytrace/...`, `radiosity/...`, `tests/...`, `benchmarks/...` or `scenes/...` path in
    backticks on a current page (``docs/notes/`` keep the paths of their time)."""
    pages = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]
    pattern = r"`((?:raytrace|radiosity|tests|benchmarks|scenes)/[\w/.-]+)(?:::[\w\[\],. =-]*)?`"
    missing = [f"{page.relative_to(ROOT)}: {path}" for page in pages
               for path in re.findall(pattern, page.read_text()) if not (ROOT / path.rstrip("/")).exists()]
    assert not missing, "paths in the docs that do not exist: " + ", ".join(missing)
