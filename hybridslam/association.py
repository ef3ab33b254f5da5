"""Unknown data association: per-particle maximum likelihood with gates and tentative landmarks.

Every particle decides on its own which landmark of its map each observation of a scan is
(Montemerlo et al., FastSLAM 2.0, IJCAI 2003, section 4; Probabilistic Robotics table 13.2).
For particle m, observation j and mapped landmark n::

    nu    = z_j - h(x_m, mu_mn)                      (bearing wrapped)
    S_z   = H_m S_mn H_m^T [+ H_x P_m H_x^T] + R     (pose term where the particle carries P_m)
    d2    = nu^T S_z^-1 nu                            squared Mahalanobis distance
    ll    = log N(nu; 0, S_z)

The rules, with thresholds from chi-square with 2 degrees of freedom:

* **gate**: a pair is a candidate when ``d2 <= chi2.ppf(gate_probability, 2)``;
* **one observation per landmark per scan**: candidates are taken greedily by likelihood,
  each taken pair removing its observation and its landmark (vectorised over particles);
* **new landmark**: an observation left unassigned whose least ``d2`` over all mapped landmarks
  exceeds ``chi2.ppf(new_landmark_probability, 2)`` starts a landmark in a free slot;
* **ignored**: an unassigned observation between the two thresholds (or losing a conflict)
  neither updates nor starts a landmark;
* **weights**: an assigned observation contributes ``ll`` under FastSLAM 1.0; under FastSLAM
  2.0 (a particle carrying ``P_m``) ``ll`` only decides the association, and the weight comes
  from the update at the sampled pose with the proposal's correction ``log p(x) - log q(x)``
  (:mod:`hybridslam.fastslam.refined`). A new or ignored one contributes
  ``log p_new = -d2_new / 2 - log(2 pi) - log det(R) / 2``, the density of an observation
  right at the new-landmark threshold (the ``p0`` of Montemerlo et al.), so a particle that
  cannot explain an observation pays for it;
* **tentative landmarks**: a landmark seen fewer than ``confirm_hits`` times is tentative;
  each scan in which a tentative landmark is in view (predicted range within ``sensor_range``,
  bearing within half of ``sensor_fov``) but not assigned counts a miss, and ``max_misses``
  misses remove it. Confirmed landmarks are never removed, and only they are reported in the
  map estimate. Without configured sensor limits the largest range and |bearing| observed so
  far stand in for them.

:class:`UnknownAssociation` applies the rules to a particle set (the filter calls
:meth:`UnknownAssociation.associate`, updates, then :meth:`UnknownAssociation.remember`) and
keeps what the best particle's lineage needs to score the association against the truth
(:meth:`UnknownAssociation.statistics`, defined in ``docs/baselines.md``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from .checks import check_bool, check_int, check_keys, check_number, set_fields
from .errors import ConfigError
from .gating import annulus, gate_and_assign, greedy, lowest_free, pair_terms
from .gaussian import det2, sandwich
from .models.observation import observation_jacobians, predict_observation
from .pages import PAGE

__all__ = [
    "AssociationOptions",
    "ScanAssociation",
    "UnknownAssociation",
    "allocate_slots",
    "association_options",
    "compatibility",
    "greedy_assign",
    "in_view",
    "new_landmark_log_likelihood",
    "range_candidates",
    "slot_terms",
]


@dataclass(frozen=True)
class AssociationOptions:
    """Options of unknown association (``FilterConfig.association_options``).

    Attributes
    ----------
    gate_probability : chi-square (2 DoF) probability of the association gate, in (0, 1)
    new_landmark_probability : probability of the new-landmark threshold, >= gate_probability
    confirm_hits : sightings after which a landmark is permanent, >= 1
    max_misses : expected but missed sightings that remove a tentative landmark, >= 1
    prune : remove tentative landmarks at all
    sensor_range : [m] or None (the largest range observed so far)
    sensor_fov : full field of view [rad] or None (twice the largest |bearing| so far)
    """

    gate_probability: float = 0.99
    new_landmark_probability: float = 0.9999
    confirm_hits: int = 2
    max_misses: int = 5
    prune: bool = True
    sensor_range: float | None = None
    sensor_fov: float | None = None

    def __post_init__(self):
        o = "association_options"
        gp = check_number(o, "gate_probability", self.gate_probability, lo=0.0, hi=1.0,
                          lo_open=True, hi_open=True)
        npb = check_number(o, "new_landmark_probability", self.new_landmark_probability,
                           lo=gp, hi=1.0, hi_open=True)
        set_fields(
            self, gate_probability=gp, new_landmark_probability=npb,
            confirm_hits=check_int(o, "confirm_hits", self.confirm_hits, lo=1),
            max_misses=check_int(o, "max_misses", self.max_misses, lo=1),
            prune=check_bool(o, "prune", self.prune),
            sensor_range=None if self.sensor_range is None else check_number(
                o, "sensor_range", self.sensor_range, lo=0.0, lo_open=True, unit="m"),
            sensor_fov=None if self.sensor_fov is None else check_number(
                o, "sensor_fov", self.sensor_fov, lo=0.0, lo_open=True, unit="rad"),
        )

    @property
    def gate_d2(self) -> float:
        from scipy.stats import chi2  # imported where used: scipy.stats costs ~1 s at start-up

        return float(chi2.ppf(self.gate_probability, 2))

    @property
    def new_landmark_d2(self) -> float:
        from scipy.stats import chi2

        return float(chi2.ppf(self.new_landmark_probability, 2))


def association_options(mapping: Mapping | None, where: str = "association_options"):
    """Build :class:`AssociationOptions` from a mapping; unknown keys name themselves."""
    spec = check_keys(mapping, [f.name for f in fields(AssociationOptions)], where)
    return AssociationOptions(**spec)


# --- pure functions -------------------------------------------------------------------------
def compatibility(poses, z, means, covs, known, observation_cov, pose_covs=None):
    """Squared Mahalanobis distances and log likelihoods of every (particle, obs, landmark).

    Parameters
    ----------
    poses : (M, 3) [m, m, rad]; z : (J, 2) [m, rad]
    means, covs, known : (M, N, 2), (M, N, 2, 2), (M, N) the particles' maps
    observation_cov : (2, 2) [m^2, rad^2]
    pose_covs : (M, 3, 3) or None, pose uncertainty added to the innovation covariance

    Returns
    -------
    d2 : (M, J, N), ``inf`` where the slot is not known; loglik : (M, J, N), ``-inf`` there.
    """
    d2 = np.empty((poses.shape[0], len(z), means.shape[1]))
    ll = np.empty_like(d2)
    pair_terms(*slot_terms(poses, z, means, covs, known, observation_cov, pose_covs), d2, ll)
    return d2, ll


def slot_terms(poses, z, means, covs, known, observation_cov, pose_covs=None):
    """The per-(particle, landmark) part of :func:`compatibility`, in numpy: ``z`` (J, 2),
    the predicted observations (M, N, 2), ``S_z`` (M, N, 2, 2), ``log det S_z`` (M, N) and
    ``known`` (M, N) bool, contiguous, as the kernels of ``hybridslam.gating`` take them."""
    x = poses[:, None, :]  # (M, 1, 3)
    # unknown slots hold arbitrary means (possibly at the pose itself): masked in the kernel
    with np.errstate(divide="ignore", invalid="ignore"):
        z_pred = predict_observation(x, means)  # (M, N, 2)
        Hx, Hm = observation_jacobians(x, means)
        S_z = sandwich(Hm, covs) + observation_cov
        if pose_covs is not None:
            S_z = S_z + sandwich(Hx, pose_covs[:, None])
        logdet = np.log(det2(S_z))
    c = np.ascontiguousarray
    return (c(z, dtype=float), c(z_pred), c(S_z), c(logdet),
            c(np.broadcast_to(known, logdet.shape), dtype=bool))


def range_candidates(poses, z, means, covs, known, observation_cov, d2_max, pose_covs=None,
                     max_trace=None):
    """The landmarks that can pass a gate ``d2 <= d2_max``: a spatial pre-gate, O(M N).

    For a symmetric positive definite ``S_z`` and any unit vector ``e``,
    ``nu^T S_z^-1 nu >= (e^T nu)^2 / (e^T S_z e)`` (Cauchy-Schwarz). With ``e`` the range axis,
    ``d2 <= d2_max`` needs ``|z_range - r_n| <= sqrt(d2_max S_z[0, 0])``, and since the range
    row of ``H_m`` is a unit vector (and that of ``H_x`` too, with a zero heading entry)::

        S_z[0, 0] <= tr S_n + R[0, 0] + tr P_m[:2, :2]

    So landmark n of particle m is a candidate only if its predicted range lies within
    ``[min_j z_range - g, max_j z_range + g]``, ``g = sqrt(d2_max (max_n tr S_n + R00 +
    tr P_xy))``: the landmarks in an annulus around the particle, its sensor's reach. Every
    pair the chi-square gate (or the new-landmark threshold, with ``d2_max`` the larger)
    could accept is kept, so associations do not change.

    Parameters
    ----------
    poses : (M, 3); z : (J, 2); means, covs, known : (M, N, 2), (M, N, 2, 2), (M, N)
    observation_cov : (2, 2); d2_max : float; pose_covs : (M, 3, 3) or None
    max_trace : (M,) or None, ``max_n tr S_n`` over each particle's known landmarks where the
        caller has it (then ``covs`` is not read; :meth:`ParticleSet.max_trace`)

    Returns
    -------
    slots : (M, K) int64 candidate slots of each particle in increasing order (padded with 0);
    valid : (M, K) bool, False on the padding. ``K`` is the largest count over particles.
    """
    m, n = poses.shape[0], means.shape[1]
    if len(z) == 0 or n == 0:
        return np.zeros((m, 0), dtype=np.int64), np.zeros((m, 0), dtype=bool)
    # g per particle (its largest landmark spread): looser than per landmark, fewer passes
    if max_trace is None:
        max_trace = np.max(np.where(known, covs[..., 0, 0] + covs[..., 1, 1], 0.0), axis=1,
                           initial=0.0)
    lo, hi = _annulus_bounds(z, observation_cov, d2_max, pose_covs, max_trace)
    # the dense maps as one page per particle
    return _annulus(np.arange(m)[:, None], means, known, n, n, poses, lo, hi)


def _annulus_bounds(z, observation_cov, d2_max, pose_covs, max_trace):
    """(lo, hi) (M,): the squared-range bounds of :func:`range_candidates`."""
    spread = max_trace + observation_cov[0, 0]
    if pose_covs is not None:
        spread = spread + pose_covs[:, 0, 0] + pose_covs[:, 1, 1]
    # a relative and an absolute slack keep the test conservative under rounding
    g = np.sqrt(d2_max * np.abs(spread)) * (1.0 + 1e-6) + 1e-9
    hi = (np.max(z[:, 0]) + g) ** 2 * (1.0 + 1e-9)
    lo = np.maximum(np.min(z[:, 0]) - g, 0.0) ** 2 * (1.0 - 1e-9)
    return lo, hi


def _annulus(page_table, means, known, page, capacity, poses, lo, hi):
    """:func:`hybridslam.gating.annulus`, counted then filled: (slots, valid) (M, K)."""
    m = poses.shape[0]
    c = np.ascontiguousarray
    args = (c(page_table, dtype=np.int64), c(means, dtype=float), c(known, dtype=bool), page,
            capacity, c(poses, dtype=float), c(lo, dtype=float), c(hi, dtype=float))
    count = np.zeros(m, dtype=np.int64)
    annulus(*args, np.zeros((m, 0), dtype=np.int64), np.zeros((m, 0), dtype=bool), count)
    k = int(count.max(initial=0))
    slots = np.zeros((m, k), dtype=np.int64)
    valid = np.zeros((m, k), dtype=bool)
    if k:
        annulus(*args, slots, valid, count)
    return slots, valid


def greedy_assign(loglik, gated) -> np.ndarray:
    """Per particle, take gated (observation, landmark) pairs by decreasing likelihood, each
    taken pair removing its observation and its landmark.

    Parameters
    ----------
    loglik : (M, J, N); gated : (M, J, N) bool

    Returns
    -------
    (M, J) int64 landmark slot of each observation, -1 where none was assigned.
    """
    m, j, n = loglik.shape
    out = np.full((m, j), -1, dtype=np.int64)
    if j == 0 or n == 0:
        return out
    greedy(np.ascontiguousarray(np.where(gated, loglik, -np.inf)), out)
    return out


def allocate_slots(known, new) -> np.ndarray:
    """The lowest free slots of each particle for its new observations.

    Parameters
    ----------
    known : (M, N) bool; new : (M, J) bool, with ``new.sum(1) <= (~known).sum(1)``

    Returns
    -------
    (M, J) int64 slots where ``new``, 0 elsewhere.
    """
    m, n = known.shape
    if n and np.any(new.sum(axis=1) > (~known).sum(axis=1)):
        raise ConfigError("allocate_slots: not enough free slots; grow the particle set first")
    free_first = np.argsort(known, axis=1, kind="stable")  # free slots first, by index
    rank = np.cumsum(new, axis=1) - 1
    rows = np.arange(m)[:, None]
    slots = free_first[rows, np.clip(rank, 0, max(n - 1, 0))] if n else np.zeros_like(rank)
    return np.where(new, slots, 0).astype(np.int64)


def in_view(poses, means, known, sensor_range, half_fov) -> np.ndarray:
    """(M, N) bool: known landmarks whose predicted range is within ``sensor_range`` [m] and
    |bearing| within ``half_fov`` [rad] from ``poses`` (M, 3)."""
    with np.errstate(invalid="ignore"):
        z_pred = predict_observation(poses[:, None, :], means)
    return known & (z_pred[..., 0] <= sensor_range) & (np.abs(z_pred[..., 1]) <= half_fov)


def new_landmark_log_likelihood(observation_cov, new_landmark_d2: float) -> float:
    """``log N`` of an observation at squared Mahalanobis distance ``new_landmark_d2`` under
    ``observation_cov`` (2, 2): the weight of a new or ignored observation."""
    return float(-0.5 * new_landmark_d2 - np.log(2.0 * np.pi)
                 - 0.5 * np.log(det2(np.asarray(observation_cov, dtype=float))))


# --- the filter's side ----------------------------------------------------------------------
@dataclass
class ScanAssociation:
    """One scan's association for every particle: ``slots`` (M, J) int64, ``used`` (M, J)
    bool (ignored observations are False), ``new`` (M, J) bool (start a landmark), and
    ``log_weight`` (M,) of the new and ignored observations (``J log p_new`` at most)."""

    slots: np.ndarray
    used: np.ndarray
    new: np.ndarray
    log_weight: np.ndarray


class UnknownAssociation:
    """Unknown association for a FastSLAM filter (any proposal, with or without stages).

    Keeps, per scan, every particle's slot of each observation and the lineage that maps the
    particles after the scan to those at its start, so that the association of the final best
    particle can be scored against the truth.
    """

    def __init__(self, options: AssociationOptions):
        self.options = options
        self.max_range = 0.0
        self.max_abs_bearing = 0.0
        # per scan: (slots (M, J), used (M, J), new (M, J), lineage (M,) after the scan)
        self.records: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self.counts = Counter()

    def _limits(self, z):
        if len(z):
            self.max_range = max(self.max_range, float(np.max(z[:, 0])))
            self.max_abs_bearing = max(self.max_abs_bearing, float(np.max(np.abs(z[:, 1]))))
        o = self.options
        rng = o.sensor_range if o.sensor_range is not None else self.max_range
        half = 0.5 * o.sensor_fov if o.sensor_fov is not None else self.max_abs_bearing
        return rng, half

    def associate(self, p, z, observation_cov, pose_covs=None) -> ScanAssociation:
        """Associate the scan ``z`` (J, 2) for every particle of the set ``p``: prune missed
        tentative landmarks, make room for new ones, count hits (``p`` changes in place).

        ``pose_covs`` (M, 3, 3) or None: pose uncertainty the particles carry (FastSLAM 2.0).
        The filter then updates with the returned slots and calls :meth:`remember`.
        """
        o = self.options
        p.ensure_association_arrays()
        m = p.size
        rows = np.arange(m)
        # pre-gate: only landmarks in reach enter the (M, J, K) compatibility arrays; slots
        # are in increasing order, so the greedy's ties resolve as over all N slots
        known = p.known.copy()  # kept current through the pruning below
        if len(z) and p.capacity:  # range_candidates on the pages, not the dense maps
            lo, hi = _annulus_bounds(z, observation_cov, max(o.gate_d2, o.new_landmark_d2),
                                     pose_covs, p.max_trace())
            cand, valid = _annulus(p.page_table, p.pool.means, p.pool.known, PAGE, p.capacity,
                                   p.poses, lo, hi)
        else:
            cand, valid = np.zeros((m, 0), dtype=np.int64), np.zeros((m, 0), dtype=bool)
        mu_c, S_c, _ = p.gather(cand)
        # compiled per particle: no (M, J, K) arrays (hybridslam.gating)
        local = np.full((m, len(z)), -1, dtype=np.int64)
        least = np.empty((m, len(z)))
        gate_and_assign(*slot_terms(p.poses, z, mu_c, S_c, valid, observation_cov, pose_covs),
                        o.gate_d2, local, least)
        assigned = np.where(local >= 0, np.take_along_axis(cand, np.maximum(local, 0), axis=1)
                            if cand.shape[1] else -1, -1)
        new = (assigned < 0) & (least > o.new_landmark_d2)
        ignored = (assigned < 0) & ~new

        sensor_range, half_fov = self._limits(z)
        if o.prune and p.capacity:
            # only tentative landmarks can be missed or dropped: work on those entries alone
            tr, tn = np.nonzero(known & (p.hits < o.confirm_hits))
            if tr.size:
                seen = np.zeros(known.shape, dtype=bool)
                r, c = np.nonzero(assigned >= 0)
                seen[r, assigned[r, c]] = True
                zp = predict_observation(p.poses[tr], p.gather_pairs(tr, tn))
                view = (zp[:, 0] <= sensor_range) & (np.abs(zp[:, 1]) <= half_fov)  # in_view
                p.misses[tr, tn] += view & ~seen[tr, tn]
                d = p.misses[tr, tn] >= o.max_misses
                dr, dn = tr[d], tn[d]
                p.forget(dr, dn)
                known[dr, dn] = False
                p.hits[dr, dn] = 0
                p.misses[dr, dn] = 0
                self.counts["pruned"] += int(d.sum())

        p.ensure_capacity(int(np.max(known.sum(axis=1) + new.sum(axis=1), initial=0)))
        free = 0
        if new.any():  # allocate_slots on the pages (pruned slots are free there already)
            free = np.zeros(new.shape, dtype=np.int64)
            if not lowest_free(p.page_table, p.pool.known, PAGE, p.capacity, new, free):
                raise ConfigError("allocate_slots: not enough free slots")
        slots = np.where(assigned >= 0, assigned, free)
        used = ~ignored
        r, c = np.nonzero(used)
        p.hits[r, slots[r, c]] += 1
        p.misses[r, slots[r, c]] = np.where(new[r, c], 0, p.misses[r, slots[r, c]])
        self.counts["assigned"] += int((assigned >= 0).sum())
        self.counts["new"] += int(new.sum())
        self.counts["ignored"] += int(ignored.sum())

        log_p_new = new_landmark_log_likelihood(observation_cov, o.new_landmark_d2)
        p.lineage = rows.copy()
        return ScanAssociation(slots, used, new, (new | ignored).sum(axis=1) * log_p_new)

    def remember(self, scan: ScanAssociation, p) -> None:
        """Keep the scan's association and the lineage of the particles ``p`` after the
        filter's update (resampling reorders them)."""
        self.records.append((scan.slots, scan.used, scan.new, p.lineage.copy()))

    def reported(self, particles) -> np.ndarray:
        """(M, N) bool: the landmarks a map estimate reports, the confirmed ones (all known
        ones when pruning is off); a tentative landmark may still be a ghost."""
        if not self.options.prune or particles.hits is None:
            return particles.known.copy()
        return particles.known & (particles.hits >= self.options.confirm_hits)

    def lineage_slots(self, final_index: int):
        """Per scan, the (J,) slots, used and new flags of the ancestors of particle
        ``final_index`` (an index of the current particle set)."""
        out = []
        cur = int(final_index)
        for slots, used, new, lineage in reversed(self.records):
            cur = int(lineage[cur])
            out.append((slots[cur], used[cur], new[cur]))
        return out[::-1]

    def statistics(self, final_index: int, obs_rows, obs_true_id, final_known) -> dict:
        """Association scores of the best particle's lineage (see ``docs/baselines.md``).

        Parameters
        ----------
        final_index : the particle whose map is the estimate
        obs_rows : list of (J,) episode observation indices, one per scan, in scan order
        obs_true_id : (J_total,) true landmark id of each observation of the episode
        final_known : (N,) bool, that particle's mapped slots at the end
        """
        instance_of_slot: dict[int, int] = {}
        truth_of_instance: dict[int, Counter] = {}
        pairs = []  # (instance, true id) of every assigned observation
        n_ignored = n_total = 0
        for (slots, used, new), rows in zip(self.lineage_slots(final_index), obs_rows,
                                                strict=True):
            n_total += len(rows)
            for s, u, nw, row in zip(slots.tolist(), used.tolist(), new.tolist(), rows.tolist(),
                                     strict=True):
                if not u:
                    n_ignored += 1
                    continue
                if nw or s not in instance_of_slot:
                    # a slot freed by pruning and taken again holds a different landmark
                    instance_of_slot[s] = len(truth_of_instance)
                    truth_of_instance[instance_of_slot[s]] = Counter()
                inst, true_id = instance_of_slot[s], int(obs_true_id[row])
                truth_of_instance[inst][true_id] += 1
                pairs.append((inst, true_id))
        majority = {i: c.most_common(1)[0][0] for i, c in truth_of_instance.items()}
        wrong = sum(majority[i] != t for i, t in pairs)
        alive_ids = [majority[instance_of_slot[s]] for s in np.flatnonzero(final_known).tolist()
                     if s in instance_of_slot]
        return {
            "association_error_rate": wrong / len(pairs) if pairs else float("nan"),
            "association_ignored_rate": n_ignored / n_total if n_total else float("nan"),
            "landmarks_duplicated": int(len(alive_ids) - len(set(alive_ids))),
        }
