"""Write the "Layers" table of docs/architecture.md from the layer rule (test/layer_rule.py).

.venv/bin/python bench/layer_table.py            # print the table
.venv/bin/python bench/layer_table.py --doc      # replace it in docs/architecture.md
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test"))

from _doc_section import replace_section  # noqa: E402
from layer_rule import TABLE_BEGIN, TABLE_END, render_table  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--doc", action="store_true", help="write docs/architecture.md")
    args = parser.parse_args()
    table = render_table()
    if args.doc:
        replace_section(ROOT / "docs" / "architecture.md", TABLE_BEGIN, TABLE_END, table)
    else:
        print(table, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
