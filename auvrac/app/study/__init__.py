"""`auvrac reproduce`: the paper's simulation study (section IV), end to end.

Regenerates what is stale, simulates Case I (Theorem 1, rho = 1 and 0.3) and
Case II (Remark 5), writes Figures 1-6 and a summary (Markdown and JSON)
with measured numbers, and says plainly where the result differs from the
paper's claims; beyond the paper, actuator limits (Figs. 7 and 10), the
baselines (Fig. 9), persistent excitation (Fig. 11), the frequency response
(Fig. 12) and the shipped campaigns (Fig. 8).

- :mod:`~auvrac.app.study.cases`: which scenarios, baselines and campaigns; the parts;
- :mod:`~auvrac.app.study.measures`: what is measured of a run;
- :mod:`~auvrac.app.study.summary`: the Markdown summary;
- :mod:`~auvrac.app.study.inequalities`: the integrated inequalities along the runs;
- :mod:`~auvrac.app.study.run`: the reproduction itself.
"""

from .cases import (
    BASELINES,
    CASES,
    PARTS,
    PE_CASES,
    SATURATION_CASES,
    SATURATION_STUDIES,
    SETTLE_TIME,
    SaturationStudy,
    baseline_name,
    baseline_run,
    baseline_scenario,
    study_parts,
)
from .inequalities import along_runs
from .measures import baseline_verdicts, noise_rms_prediction, summarize
from .run import Reproduction, reproduce

__all__ = ["CASES", "PE_CASES", "SATURATION_CASES", "SATURATION_STUDIES", "SaturationStudy", "SETTLE_TIME",
           "Reproduction", "reproduce", "noise_rms_prediction", "summarize", "along_runs", "baseline_run",
           "baseline_name", "baseline_scenario", "BASELINES", "PARTS", "study_parts", "baseline_verdicts"]
