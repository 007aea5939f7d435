"""The application layer: the one floor that calls both stages.

The command line (:mod:`~auvrac.app.cli`), the facade's implementation
(:mod:`~auvrac.app.api`), the pipeline that regenerates what is stale
(:mod:`~auvrac.app.pipeline`), the reproduction of the paper's study
(:mod:`~auvrac.app.study`), the verifier's glue (:mod:`~auvrac.app.verification`),
the export of a law to C (:mod:`~auvrac.app.export`) and campaigns
(:mod:`~auvrac.app.campaign`). Nothing in :mod:`auvrac.derive`,
:mod:`auvrac.runtime` or :mod:`auvrac.core` imports it.
"""
