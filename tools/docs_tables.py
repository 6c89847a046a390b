"""Regenerate the generated tables in docs/ (``python tools/docs_tables.py``; ``--check`` fails
when a table is out of date, as the test suite does).

A generated block sits between ``<!-- generated: NAME -->`` and ``<!-- end generated -->`` in a
Markdown file; NAME is one of :data:`GENERATORS`, each a function of the package that returns
the block's Markdown from the package's own declarations (never typed by hand).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- generated: (?P<name>[\w.-]+) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)


def _constraints() -> str:
    from pinospine.constraints import markdown_table

    return markdown_table()


def _joint_ranges() -> str:
    from pinospine.constraints import joint_range_table

    return joint_range_table()


GENERATORS = {"constraints": _constraints, "joint_ranges": _joint_ranges}


def render(text: str) -> str:
    """``text`` with every generated block replaced by its generator's output."""

    def sub(mo: re.Match) -> str:
        name = mo.group("name")
        if name not in GENERATORS:
            raise SystemExit(f"unknown generated block {name!r} (known: {', '.join(GENERATORS)})")
        return mo.group(1) + GENERATORS[name]().rstrip("\n") + "\n" + mo.group(4)

    return BLOCK.sub(sub, text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a generated table is out of date")
    args = ap.parse_args(argv)
    stale = []
    for path in sorted((ROOT / "docs").rglob("*.md")):
        text = path.read_text()
        new = render(text)
        if new != text:
            stale.append(path.relative_to(ROOT))
            if not args.check:
                path.write_text(new)
    for p in stale:
        print(("out of date: " if args.check else "regenerated: ") + str(p))
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
