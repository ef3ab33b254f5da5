"""FastSLAM 1.0 and 2.0 (:class:`FastSLAM`), split by concern:

- :mod:`.filter`: the filter, predict and the epoch pipeline;
- :mod:`.proposal`: :class:`MotionProposal` (1.0) and :class:`RefinedProposal` (2.0);
- :mod:`.epoch`: the :class:`Epoch` snapshot, the :class:`EpochContext` stages see, the commit;
- :mod:`.slots`: the landmark id -> slot map of known association.
"""

from .epoch import Epoch, EpochContext, EpochRecord, MoveEvent, StageCall, commit
from .filter import PLACEMENTS, EpochReport, FastSLAM
from .proposal import PROPOSALS, MotionProposal, RefinedProposal, make_proposal
from .slots import SlotMap

__all__ = [
    "PLACEMENTS",
    "PROPOSALS",
    "Epoch",
    "EpochContext",
    "EpochRecord",
    "EpochReport",
    "FastSLAM",
    "MotionProposal",
    "MoveEvent",
    "RefinedProposal",
    "SlotMap",
    "StageCall",
    "commit",
    "make_proposal",
]
