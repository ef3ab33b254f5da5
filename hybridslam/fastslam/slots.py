"""The landmark slot map of known association: a landmark id is one slot of every particle."""

from __future__ import annotations

import numpy as np


class SlotMap:
    """Landmark id -> slot, slots allocated in order of first sight.

    ``slot_ids`` (N,) is the id of each slot (the map estimate's ids).
    """

    def __init__(self):
        self.slot_of_id: dict[int, int] = {}
        self.slot_ids = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.slot_of_id)

    def slots_for_ids(self, ids) -> np.ndarray:
        """Slots (J,) of landmark ids (J,), allocating slots for ids never seen (a loop over
        the epoch's observations, not over particles)."""
        out = np.empty(len(ids), dtype=np.int64)
        for j, lid in enumerate(np.asarray(ids).tolist()):
            slot = self.slot_of_id.get(lid)
            if slot is None:
                slot = len(self.slot_of_id)
                self.slot_of_id[lid] = slot
                self.slot_ids = np.append(self.slot_ids, lid)
            out[j] = slot
        return out
