"""A tqdm progress bar on stderr over control steps (or nothing), for the episode sources and
the filter."""

from __future__ import annotations

import sys

__all__ = ["Bar", "progress_enabled"]


def progress_enabled(setting) -> bool:
    """``progress`` config: None shows a bar only when stderr is a terminal."""
    return sys.stderr.isatty() if setting is None else bool(setting)


class Bar:
    """A tqdm bar on stderr over control steps, or nothing; ``callback`` is what
    ``simulate`` and ``run_variant`` take as ``progress`` (None when disabled)."""

    def __init__(self, enabled: bool, total: int, desc: str):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit="step", file=sys.stderr,
                            dynamic_ncols=True, leave=False)

    def __call__(self, step: int, total: int) -> None:
        if step > self.bar.total:
            self.bar.total = step if step == total else step + 1
        self.bar.update(step - self.bar.n)

    @property
    def callback(self):
        return self if self.bar is not None else None

    def close(self):
        if self.bar is not None:
            self.bar.close()
