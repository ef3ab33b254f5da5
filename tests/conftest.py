"""Shared pytest fixtures. Other helpers may add theirs here."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

MRCLAM_URL = "http://asrl.utias.utoronto.ca/datasets/mrclam/"
MRCLAM_ENV = "HYBRIDSLAM_MRCLAM"
_SHARED_MRCLAM = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "mrclam"


def find_mrclam(dataset: int = 6) -> Path | None:
    """The MRCLAM ``dataset<N>`` folder, or None.

    Looks in ``$HYBRIDSLAM_MRCLAM`` (a folder holding ``dataset6/`` etc., or a dataset folder
    itself), then in ``<repo>/../shared/data/mrclam/``. A dataset folder holds ``Barcodes.dat``.
    """
    roots = [Path(os.environ[MRCLAM_ENV])] if os.environ.get(MRCLAM_ENV) else []
    roots.append(_SHARED_MRCLAM)
    for root in roots:
        for folder in (root, root / f"dataset{dataset}"):
            if (folder / "Barcodes.dat").is_file():
                return folder
    return None


@pytest.fixture(scope="session")
def mrclam_dir() -> Path:
    """The MRCLAM dataset 6 folder; skips the test when the dataset is not on this machine."""
    folder = find_mrclam(6)
    if folder is None and os.environ.get("CI") == "true":
        # CI always has the data beside the checkout: there a missing dataset is a failure
        pytest.fail(f"MRCLAM dataset 6 not found under {_SHARED_MRCLAM} on CI", pytrace=False)
    if folder is None:
        pytest.skip(
            f"MRCLAM dataset 6 not found: set {MRCLAM_ENV} to a folder holding dataset6/ (or to "
            f"dataset6 itself), or unpack it into {_SHARED_MRCLAM}; download from {MRCLAM_URL}"
        )
    return folder
