"""Why GA/PSO donors must exclude relatives, not only holders of the particle's poses.

Populations of 4 copies of one exact sample of the two-epoch block posterior of
``tests/test_resample_move.py`` each take one walk step (still exact samples, now with no pose
in common), then one GA-centred Metropolis move, the donors drawn inside the population as in
a filter whose copies of one parent are all the donors there are. Printed: the z-scores of
the moved blocks' first and second moments against independent exact samples (pass: all
below 4.5), with the donor rule of 2026-12-20 (refuse a donor holding one of the particle's
poses bit for bit: the walk-separated copies are all donors) and with today's (refuse every
particle of a common sampler: here no donor, the GA falls back to prior draws)::

    python benchmarks/rm_relatives_check.py [POPULATIONS]   # 12000: about 40 s

On 2026-12-22 (AMD EPYC VM): the pose rule's second moments 5-8 standard errors off, today's
rule within 1.2.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_resample_move import _z_scores, relatives_after_a_ga_move  # noqa: E402


def pose_labels(target, d):
    """(L, M) per lag epoch, equal labels for equal poses: the donor rule until 2026-12-22."""
    block = target.poses(d, np.arange(d.shape[0]))
    return np.stack([np.unique(np.ascontiguousarray(block[:, k]), axis=0,
                               return_inverse=True)[1].reshape(-1)
                     for k in range(block.shape[1])])


def main(populations: int = 12_000, copies: int = 4) -> None:
    for name, rule in (("pose equality (until 2026-12-22)", pose_labels),
                       ("common sampler (today)",
                        lambda target, d: np.zeros((2, copies), dtype=np.int64))):
        big, d_ref, out = relatives_after_a_ga_move(populations, copies, rule)
        z = _z_scores(big, d_ref, out)
        print(f"{name}: first moments {np.round(z[:6], 1)}, second {np.round(z[6:], 1)}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 12_000)
