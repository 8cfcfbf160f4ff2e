"""Print the one shell command of a README section: ``python3 .ci/readme_command.py "Run the tests"``.

The section is the text under the Markdown heading of that title, up to the next heading; it must hold
exactly one fenced ``bash`` block of exactly one command. Anything else is an error (exit status 1), so CI
can never run an empty or stale command. Standard library only: it runs before any venv exists.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def readme_command(heading: str, text: str | None = None) -> str:
    """The command in the one ``bash`` block under ``heading`` (raises ``ValueError`` naming what is wrong)."""
    text = README.read_text(encoding="utf-8") if text is None else text
    fence = re.compile(r"^```.*?^```[ \t]*$", flags=re.S | re.M)
    bare = fence.sub(lambda m: "\0" * len(m.group()), text)    # headings inside code blocks are not headings
    found = [m for m in re.finditer(r"^(#+)[ \t]+(.+?)[ \t]*$", bare, flags=re.M) if m.group(2) == heading]
    if len(found) != 1:
        raise ValueError(f"README.md: heading {heading!r}: found {len(found)}, expected exactly one")
    after = re.search(r"^#+[ \t]", bare[found[0].end():], flags=re.M)
    section = text[found[0].end(): found[0].end() + after.start() if after else len(text)]
    blocks = re.findall(r"^```bash[ \t]*\n(.*?)^```[ \t]*$", section, flags=re.S | re.M)
    if len(blocks) != 1:
        raise ValueError(f"README.md: section {heading!r}: {len(blocks)} bash blocks, expected exactly one")
    lines = [line for line in blocks[0].splitlines() if line.strip()]
    if len(lines) != 1:
        raise ValueError(f"README.md: section {heading!r}: the bash block has {len(lines)} lines, expected one command")
    return lines[0].strip()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit('usage: python3 .ci/readme_command.py "HEADING"')
    try:
        print(readme_command(sys.argv[1]))
    except (OSError, ValueError) as exc:
        sys.exit(f"{sys.argv[0]}: {exc}")
