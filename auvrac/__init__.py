"""auvrac: robust adaptive motion control for underwater vehicles.

Stages, each importable alone and depending only on the one before it:

- :mod:`auvrac.derive` (SymPy): vehicle file -> symbolic 6-DOF model,
  controllers, Lyapunov obligations, CasADi -> C source.
- :mod:`auvrac.generated`: the committed C sources and manifests.
- :mod:`auvrac.runtime` (CasADi, NumPy): load compiled code, simulate.

The command line (:mod:`auvrac.cli`) is the one place that calls both derive
and runtime.
"""

__version__ = "0.1.0"
