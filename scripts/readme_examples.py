#!/usr/bin/env python3
"""Run the Python examples of README.md exactly as a reader would.

    .venv/bin/python scripts/readme_examples.py

Takes every ```python block of README.md, in order, and runs each in the
repository root (where the README's paths point), after the README's main
job has written results/fig2/. Exits non-zero, naming the block, if one
fails or if the README has none: the README's promise that any result loads
in pandas, polars and DuckDB is then checked on every CI run.
"""

import re
import sys
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def blocks(text: str) -> list[tuple[int, str]]:
    """(line number, code) of every ```python block."""
    out = []
    for m in re.finditer(r"^```python\n(.*?)^```", text, flags=re.S | re.M):
        out.append((text[: m.start()].count("\n") + 1, m.group(1)))
    return out


def main() -> int:
    readme = ROOT / "README.md"
    found = blocks(readme.read_text(encoding="utf-8"))
    if not found:
        print(f"{readme}: no ```python block to run", file=sys.stderr)
        return 1
    for line, code in found:
        print(f"== README.md line {line}")
        try:
            exec(compile(code, f"README.md:{line}", "exec"), {"__name__": "__readme__"})
        except Exception:  # noqa: BLE001 - report any failure of the example
            traceback.print_exc()
            print(f"README.md line {line}: the example fails; fix the README or the code", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    import os

    os.chdir(ROOT)
    sys.exit(main())
