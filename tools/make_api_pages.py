"""Write the API reference's pages (docs/api/*.rst), one per floor: `python tools/make_api_pages.py`.

Every module of the package gets an ``automodule`` entry; tests/test_api_docs.py
checks that the pages are current, so that a new module is never left out.
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

API = Path(__file__).resolve().parents[1] / "docs" / "api"

FLOORS = [
    ("facade", "The facade", "The nouns and verbs most users need: ``import auvrac``.", "auvrac"),
    ("core", "auvrac.core: the contract",
     "What derive and runtime share: vehicle files, names, laws, layouts, errors.", "auvrac.core"),
    ("derive", "auvrac.derive: the symbolic stage",
     "SymPy: the model, the controllers, the verifier, code generation.", "auvrac.derive"),
    ("runtime", "auvrac.runtime: the numeric stage",
     "CasADi and NumPy: loading compiled code, simulation, campaigns, plots.", "auvrac.runtime"),
    ("app", "auvrac.app: the command line and its glue",
     "The one floor that calls both stages: CLI, API, study, export, campaigns.", "auvrac.app"),
]


def modules(root: str) -> list[str]:
    """``root`` and every module below it, sorted."""
    package = importlib.import_module(root)
    found = [root] + [m.name for m in pkgutil.walk_packages(package.__path__, root + ".")]
    return sorted(name for name in found if not name.endswith("__main__"))


def page(title: str, blurb: str, root: str, facade: bool) -> str:
    """The reST of one floor's page."""
    lines = [title, "=" * len(title), "", blurb, ""]
    for name in [root] if facade else modules(root):
        lines += [name, "-" * len(name), "", f".. automodule:: {name}", "   :members:"]
        lines += ["   :no-index:", ""] if facade else [""]   # the facade's names are documented where they live
    return "\n".join(lines)


def pages() -> dict[str, str]:
    """Every page's file name and text, the index included."""
    index = ["auvrac API reference", "====================", "",
             "Built from the docstrings (numpydoc) by ``.venv/bin/sphinx-build -W docs/api docs/api/_build``;",
             "``docs/architecture.md`` says how the floors depend on each other.", "",
             ".. toctree::", "   :maxdepth: 1", ""]
    out = {}
    for key, title, blurb, root in FLOORS:
        index.append(f"   {key}")
        out[f"{key}.rst"] = page(title, blurb, root, facade=key == "facade")
    out["index.rst"] = "\n".join(index) + "\n"
    return out


def main() -> None:
    for name, text in pages().items():
        (API / name).write_text(text)
        print("wrote", API / name)


if __name__ == "__main__":
    main()
