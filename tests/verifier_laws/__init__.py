"""Laws of one's own for the verifier, each with its expected verdict and a one-line argument.

Every entry is a ``declare(sig)`` as a user of ``auvrac verify --file`` would
write it (:class:`Case`). ``first_round`` holds the laws of the first battery
(false accepts and false rejects of the verifier before); ``second_round``
the classes a held-out set of 56 user laws found (a law redescribing the
plant through its own signals, constants out of range, sizes, the law's own
assumptions, normal forms, definiteness), one right and one wrong law each.
"""

from .first_round import CASES as FIRST_ROUND
from .first_round import Case
from .second_round import CASES as SECOND_ROUND

CASES = FIRST_ROUND + SECOND_ROUND

__all__ = ["CASES", "Case", "FIRST_ROUND", "SECOND_ROUND"]
