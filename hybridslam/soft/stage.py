"""The shape of a soft-computing stage.

A stage has a ``label``, a ``placement`` (``proposal``, ``weights`` or ``after_resampling``:
where in the epoch the filter calls it), ``needs_prior`` (the filter then carries each
particle's motion prior over the epoch) and one method, :meth:`Stage.centres`, that proposes
centres for some particles. Its *move* (:mod:`hybridslam.soft.moves`, chosen by the options'
``correction``) applies them. Calling the stage with an
:class:`~hybridslam.fastslam.epoch.EpochContext` does both and records the weights before and
after in ``ctx.record``.

A stage's options are a frozen dataclass with at least ``label``, ``placement``,
``correction``, ``proposal_scale`` and ``record_weights``.
"""

from __future__ import annotations

from .moves import move_class


class Stage:
    """Base of the stages; a subclass sets ``Options`` and writes :meth:`centres`."""

    Options: type = None  # the options dataclass (built by hybridslam.soft.build_stage)
    needs_prior = True

    def __init__(self, options):
        self.options = options
        self.move = move_class(options.correction)(options.placement, options.proposal_scale)

    @property
    def label(self) -> str:
        return self.options.label

    @property
    def placement(self) -> str:
        return self.options.placement

    @property
    def record_weights(self) -> bool:
        return self.options.record_weights

    def collectors(self) -> list:
        """Collectors (:mod:`hybridslam.collect`) this stage adds to every run; none here."""
        return []

    def start_run(self) -> None:
        """A filter run begins (:class:`~hybridslam.fastslam.filter.FastSLAM` calls it): a
        stage that keeps state across epochs drops the last run's. None here."""

    def centres(self, ctx):
        """``(centres (M, 3), mask (M,) bool)`` of the particles to move, or None."""
        raise NotImplementedError

    def __call__(self, ctx) -> None:
        ctx.record.stage_started(self.label, ctx.particles.log_weights)
        proposed = self.centres(ctx)
        if proposed is not None:
            self.move.apply(ctx, self.label, *proposed)
        ctx.record.stage_finished(ctx.particles.log_weights)
