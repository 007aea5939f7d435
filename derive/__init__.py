"""auvrac.derive: vehicle files to symbolic models, controllers and C source (SymPy)."""

import os as _os
import sys as _sys

# SymPy memoises its core operations in one LRU cache per function, of SYMPY_CACHE_SIZE entries
# each (default 1000), sized when SymPy is first imported. The derivations and the verifier build
# the same subexpressions again and again: with 100,000 entries the 13 jobs of `auvrac verify
# --as-printed` take 40.8 s instead of 49.9 s in one process, for 48 MB more memory
# (tests/benchmarks/bench_verify.py). A value the user set wins; if SymPy is already imported,
# nothing changes.
if "sympy" not in _sys.modules:
    _os.environ.setdefault("SYMPY_CACHE_SIZE", "100000")
