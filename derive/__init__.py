"""auvrac.derive: vehicle files to symbolic models, controllers and C source (SymPy)."""
