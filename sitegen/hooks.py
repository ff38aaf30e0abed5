"""MkDocs hooks of the documentation site (``mkdocs build --strict``; docs/site.md).

They generate the pages that are not kept by hand, so that no text is written twice:

- ``index.md``: the README, its links to ``docs/`` made site links;
- ``cli.md``: the CLI reference, the flag table of :func:`ntrailer.cli.flag_table` and
  every command's ``--help``;
- ``api.md``: the API reference, one mkdocstrings entry per public name of
  ``ntrailer/__init__.py``.

And on every page, a link to a file of the repository outside ``docs/`` (an example, a
test) becomes the file's name in code, since the site has no copy of it.
"""

from __future__ import annotations

import io
import logging
import posixpath
import re
import sys
from contextlib import redirect_stdout
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

GENERATED = ("index.md", "cli.md", "api.md")
RUNTIME_DOCSTRINGS = {"RunConfig"}  # docstrings filled in at import (str.format of the keys)
LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")  # the text may span lines


def public_names() -> list[tuple[str, str]]:
    """``(name, where it is defined)`` of each public name of ``ntrailer/__init__.py``.

    From its ``from .module import name as name`` lines, in order: ``("simulate",
    "ntrailer.engine.simulate.simulate")``; a module (``from . import physics``) is itself.
    """
    text = (ROOT / "src" / "ntrailer" / "__init__.py").read_text(encoding="utf-8")
    out = []
    for module, name, alias in re.findall(
        r"^\s+from \.([\w.]*) import (\w+) as (\w+)(?:\s+#.*)?$", text, re.M
    ):  # a name (name as name), or a module under its public name (module as alias)
        out.append((alias, f"ntrailer.{module}.{name}" if module else f"ntrailer.{name}"))
    return out


def commands_help() -> list[tuple[str, str]]:
    """``(command, its --help text)`` of every subcommand of ``ntrailer``."""
    import argparse

    from ntrailer.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for name, p in sub.choices.items():
        buf = io.StringIO()
        with redirect_stdout(buf):
            p.print_help()
        out.append((name, buf.getvalue()))
    return out


def cli_page() -> str:
    """The CLI reference page: the flag table and every command's ``--help``."""
    from ntrailer.cli import flag_table

    parts = [
        "# Command-line reference",
        "",
        "Generated from the code at each build: the flag table of `ntrailer simulate` is "
        "`ntrailer.cli.flag_table()` (the README's), and each command's section is its "
        "`--help`.",
        "",
        "## `ntrailer simulate` flags",
        "",
        flag_table(),
        "",
    ]
    for name, text in commands_help():
        parts += [f"## `ntrailer {name}`", "", "```text", text.rstrip(), "```", ""]
    return "\n".join(parts)


def api_page() -> str:
    """The API reference page: a mkdocstrings entry per public name."""
    parts = [
        "# API reference",
        "",
        "The public names of `ntrailer` (`import ntrailer as nt`), from their docstrings "
        "(numpydoc; the equation numbers are the paper's).",
        "",
    ]
    for name, target in public_names():
        parts += [f"## `nt.{name}`", "", f"::: {target}", "    options:"]
        parts += ["      show_root_heading: false", "      heading_level: 3"]
        if name in RUNTIME_DOCSTRINGS:  # its docstring is completed when the module runs
            parts.append("      force_inspection: true")
        parts.append("")
    return "\n".join(parts)


def index_page() -> str:
    """The start page: the README as it is (its links are fixed by on_page_markdown)."""
    return (ROOT / "README.md").read_text(encoding="utf-8")


def nav_pages(nav) -> list[str]:
    """Every page a MkDocs ``nav`` lists, in order."""
    out: list[str] = []
    for item in nav or ():
        value = next(iter(item.values())) if isinstance(item, dict) else item
        if isinstance(value, list):
            out += nav_pages(value)
        elif isinstance(value, str):
            out.append(value)
    return out


def unlisted_pages(nav) -> list[str]:
    """The pages of ``docs/`` that ``nav`` leaves out (they are added under "More")."""
    listed = set(nav_pages(nav)) | set(GENERATED)
    return sorted(p.name for p in (ROOT / "docs").glob("*.md") if p.name not in listed)


def on_files(files, config):
    """Add the generated pages, and put any page the nav leaves out under "More"."""
    for name, make in (("index.md", index_page), ("cli.md", cli_page), ("api.md", api_page)):
        files.append(File.generated(config, name, content=make()))
    more = unlisted_pages(config["nav"])
    if more:  # a page added to docs/ and not yet to mkdocs.yml is still on the site
        config["nav"].append({"More": more})
    return files


def _site_link(target: str, page_dir: str, site_dir: str) -> str | None:
    """The site link of a relative link, or None for a repository file outside docs/.

    ``page_dir`` is the folder of the page's source in the repository (``.`` for the
    README), ``site_dir`` the folder it is shown from (``docs`` for the README).
    """
    path, _, anchor = target.partition("#")
    if not path:
        return target
    where = posixpath.normpath(posixpath.join(page_dir, path))  # relative to the repository
    if where == "README.md":
        where = "docs/index.md"
    if where.startswith("docs/"):  # a page or a file of the site (mkdocs checks it exists)
        return posixpath.relpath(where, site_dir) + (f"#{anchor}" if anchor else "")
    return None


def on_page_markdown(markdown, page, config, files):
    """Turn repository links into site links, or into code for files the site lacks."""
    src = page.file.src_uri
    site_dir = posixpath.dirname(posixpath.join("docs", src))
    page_dir = "." if src == "index.md" else site_dir

    def fix(m: re.Match) -> str:
        bang, text, target = m.groups()
        if re.match(r"^[a-z]+:", target) or target.startswith("#") or target.startswith("/"):
            return m.group(0)
        link = _site_link(target, page_dir, site_dir)
        if link is not None:
            return f"{bang}[{text}]({link})"
        return text if text.startswith("`") else f"`{text}`"

    parts = re.split(r"(^```.*?^```[ \t]*$)", markdown, flags=re.M | re.S)
    return "".join(p if p.startswith("```") else LINK.sub(fix, p) for p in parts)


class _RuntimeDocstrings(logging.Filter):
    """Drop griffe's complaint about a docstring completed when its module runs.

    ``RunConfig``'s docstring lists its parameters through ``{parameters}``, filled in
    by ``str.format`` at import; read without importing, that line cannot be parsed.
    Its API entry is rendered from the imported class instead (``force_inspection``).
    """

    def filter(self, record: logging.LogRecord) -> bool:
        return "Could not parse line '{parameters}'" not in record.getMessage()


def on_startup(command, dirty):
    """Install the filter of :class:`_RuntimeDocstrings` on griffe's logger."""
    for name in ("griffe", "mkdocs.plugins.griffe", "mkdocs.plugins.mkdocstrings"):
        logging.getLogger(name).addFilter(_RuntimeDocstrings())


ROLE = re.compile(r":(?:func|class|meth|attr|data|mod|exc|obj):<code>(.*?)</code>", re.S)


def _role_text(m: re.Match) -> str:
    """A Sphinx role's target as the code it names (``~a.b.C`` → ``C``, ``t <a.b>`` → ``t``)."""
    inner = m.group(1)
    if " &lt;" in inner:
        inner = inner.split(" &lt;", 1)[0]
    elif inner.startswith("~"):
        inner = inner[1:].rsplit(".", 1)[-1]
    return f"<code>{inner}</code>"


def on_page_content(html, page, config, files):
    """Show the docstrings' Sphinx roles (``:func:`x```) as the code they name."""
    return ROLE.sub(_role_text, html)
