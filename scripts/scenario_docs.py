"""Regenerate the key table of scenarios/README.md from the loader's schema.

    python scripts/scenario_docs.py
"""

from pathlib import Path

from walksim.scenario import schema_markdown

README = Path(__file__).resolve().parents[1] / "scenarios" / "README.md"
MARK = "## Every key\n\n"

text = README.read_text()
head = text.split(MARK)[0]
README.write_text(head + MARK + schema_markdown() + "\n")
print(f"wrote {README}")
