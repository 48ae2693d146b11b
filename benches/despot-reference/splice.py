#!/usr/bin/env python3
"""Writes the tables of tables.py into docs/benchmarks.md, between the
section's "### 0.1 s per step" heading and its "Commands." paragraph."""
import os
import re
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
doc = os.path.join(here, "..", "..", "docs", "benchmarks.md")
tables = subprocess.run([sys.executable, os.path.join(here, "tables.py")], capture_output=True,
                        text=True, check=True).stdout
tables = "\n".join(l for l in tables.splitlines() if not l.startswith("<!--"))
tables = re.sub(r"\n{3,}", "\n\n", tables).strip() + "\n\n"
text = open(doc, encoding="utf-8").read()
start = text.index("### 0.1 s per step")
end = text.index("Commands. Reference,", start)
open(doc, "w", encoding="utf-8").write(text[:start] + tables + text[end:])
