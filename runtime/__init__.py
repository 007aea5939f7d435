"""The runtime stage (CasADi, NumPy; no SymPy): compiled code loaded, closed loops simulated.

Build and load (:mod:`~auvrac.runtime.build`, :mod:`~auvrac.runtime.loader`: refuses stale or
foreign code), scenarios (:mod:`~auvrac.runtime.scenario`), the closed loop's numbers
(:mod:`~auvrac.runtime.closed_loop`) and its integration by CVODES
(:mod:`~auvrac.runtime.simulate`), results (:mod:`~auvrac.runtime.result`), figures,
software in the loop (:mod:`~auvrac.runtime.sil`), campaigns and linearisation.
It never imports :mod:`auvrac.derive`.
"""
