"""The generator's version, importable without SymPy.

Whether committed or cached code is up to date is decided by comparing this
with the version in its manifest; the command line makes that check before
every run, and importing :mod:`auvrac.derive.generate` for it would import
SymPy (0.45 s) into every ``auvrac simulate``.
"""

__all__ = ["GENERATOR_VERSION"]

#: Bumped whenever the generator's output changes for the same input.
GENERATOR_VERSION = "11"
