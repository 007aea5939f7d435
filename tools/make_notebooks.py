"""Write the notebooks from their cells (outputs stripped): `python tools/make_notebooks.py`.

The notebooks are sources like any other: this script is where their text lives,
so that a change to one is reviewed as a diff of Python strings.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import nbformat

sys.path.insert(0, str(Path(__file__).parent))
from notebook_cells import NOTEBOOKS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1] / "notebooks"


def main() -> None:
    for name, cells in NOTEBOOKS.items():
        nb = nbformat.v4.new_notebook()
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        for kind, text in cells:
            cell = nbformat.v4.new_markdown_cell(text.strip()) if kind == "md" else nbformat.v4.new_code_cell(
                text.strip())
            # the id is the cell's position and text, so that regenerating an unchanged notebook changes nothing
            cell["id"] = hashlib.sha256(f"{name}/{len(nb.cells)}/{text}".encode()).hexdigest()[:8]
            nb.cells.append(cell)
        nbformat.write(nb, ROOT / f"{name}.ipynb")
        print("wrote", ROOT / f"{name}.ipynb")


if __name__ == "__main__":
    main()
