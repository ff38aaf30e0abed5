"""Every generated text of the repository, rewritten by one command.

``python -m ntrailer.control._generated`` (from a checkout) rewrites, from the declarations:

- ``src/ntrailer/control/_offsets.py``: the kernels' offsets and codes
(:func:`ntrailer.control.layout.generate`);
- the flag table of ``README.md`` (:func:`ntrailer.cli.flag_table`);
- ``examples/run.toml``, the template of every run key (:func:`ntrailer.config.run.toml_template`);
- the layout tables of ``docs/controller.md`` (:meth:`ntrailer.control.layout.Layout.markdown`).

``--check`` only says which are stale (exit 1 if any). The tests check each of them, so a
new key or slot is one declaration and this command.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

README_TABLE = re.compile(
    r"(<!-- The flag table is generated.*?-->\n\n)(.*?)"
    r"(\n<!-- End of the generated flag table. -->)",
    re.S,
)
LAYOUT_TABLE = re.compile(
    r"(<!-- layout: (\w+) \(generated.*?-->\n)(.*?)(\n<!-- end of the layout -->)", re.S
)


def _readme(text: str) -> str:
    from ..cli import flag_table

    return README_TABLE.sub(lambda m: m.group(1) + flag_table() + m.group(3), text, count=1)


def _controller_doc(text: str) -> str:
    from . import layout

    def table(m: re.Match[str]) -> str:
        name = m.group(2)
        lay = layout.parameters() if name == "PARAMETERS" else getattr(layout, name)
        return m.group(1) + lay.markdown() + m.group(4)

    return LAYOUT_TABLE.sub(table, text)


def targets() -> dict[Path, Callable[[str], str]]:
    """Each generated file and the function that makes its new text from its old one."""
    from ..config.run import toml_template
    from .layout import generate

    return {
        ROOT / "src" / "ntrailer" / "control" / "_offsets.py": lambda _: generate(),
        ROOT / "README.md": _readme,
        ROOT / "examples" / "run.toml": lambda _: toml_template(),
        ROOT / "docs" / "controller.md": _controller_doc,
    }


def main(argv: list[str] | None = None) -> int:
    """Rewrite the generated texts (``--check``: only report the stale ones)."""
    args = sys.argv[1:] if argv is None else argv
    check = "--check" in args
    stale = []
    for path, make in targets().items():
        old = path.read_text(encoding="utf-8") if path.exists() else ""
        new = make(old)
        if new != old:
            stale.append(path.relative_to(ROOT))
            if not check:
                path.write_text(new, encoding="utf-8")
    for path in stale:
        print(f"{'stale' if check else 'rewrote'}: {path}")
    return 1 if check and stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
