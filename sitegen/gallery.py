"""Run the commands of docs/gallery.md and copy the figures they draw next to it.

Run: python sitegen/gallery.py [--only TITLE_WORD]

Each section of the page is a heading, a ``sh`` block of ``ntrailer`` commands and the
figures ``![...](gallery/PATH)`` that they write as ``PATH`` in the folder they run in.
The commands run in a fresh temporary folder (in this process, by
:func:`ntrailer.cli.main`), then each ``PATH`` is copied to ``docs/gallery/PATH``.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "gallery.md"


def sections(text: str) -> list[tuple[str, list[list[str]], list[str]]]:
    """``(title, [command argv], [figure path])`` of every section of the gallery page."""
    out = []
    for part in re.split(r"^## ", text, flags=re.M)[1:]:
        title = part.splitlines()[0].strip()
        (sh,) = re.findall(r"```sh\n(.*?)```", part, re.S)
        commands = [
            shlex.split(line)[1:] for line in sh.splitlines() if line.startswith("ntrailer ")
        ]
        figures = re.findall(r"!\[[^\]]*\]\(gallery/([^)]+)\)", part)
        out.append((title, commands, figures))
    return out


def run_section(commands: list[list[str]], folder: Path) -> None:
    """Run one section's commands in ``folder``; raise if one fails."""
    from ntrailer.cli import main

    here = os.getcwd()
    os.chdir(folder)
    try:
        for argv in commands:
            status = main(argv)
            if status != 0:
                raise RuntimeError(f"ntrailer {shlex.join(argv)} exited {status}")
    finally:
        os.chdir(here)


def main() -> None:
    """Run every section (or those of ``--only``) and copy its figures into docs/gallery."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="sections whose title has this word")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "src"))
    for title, commands, figures in sections(PAGE.read_text(encoding="utf-8")):
        if args.only and args.only not in title:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            run_section(commands, Path(tmp))
            for fig in figures:
                target = ROOT / "docs" / "gallery" / fig
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(Path(tmp) / fig, target)
                print(f"{title}: docs/gallery/{fig} ({target.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
