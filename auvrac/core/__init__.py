"""The contract both stages share: vehicle files, names, layouts, laws' registry, errors.

Imported by :mod:`auvrac.derive` and :mod:`auvrac.runtime` alike; imports
neither (the architecture test checks it). What is here is what the two
stages must agree on without knowing each other:

- :mod:`~auvrac.core.vehicle`, :mod:`~auvrac.core.strict_toml`, :mod:`~auvrac.core.sname`:
  the vehicle file and its validated form;
- :mod:`~auvrac.core.laws`: the registry of controller laws and their gains;
- :mod:`~auvrac.core.bundle_names`, :mod:`~auvrac.core.layout`: what generated code is called,
  what it is generated from, and where every block of its vectors sits;
- :mod:`~auvrac.core.errors`: the one exception tree;
- :mod:`~auvrac.core.file_identity`, :mod:`~auvrac.core.output_paths`, :mod:`~auvrac.core.cores`,
  :mod:`~auvrac.core.user_code`: files kept while unchanged, output locations checked up front,
  worker counts, a user's Python file loaded as theirs.
"""
