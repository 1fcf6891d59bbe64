"""RF during the search (beyond the paper, which localizes the tags once, after the scan).

The reader keeps reading on every move after the scan. A tag that stops answering after a
grasp has most likely left the pile with the gripper, so its kernel goes: the region under
it must not stay "occupied by a tagged item" once that item is in the bin. Silence is
weighed by how often the tag was heard before: one that lay where a holding grasp changed
the scene goes at once, any other once its silence would be unlikely (at most
:data:`SILENCE_CHANCE`) for a tag still in the pile; a tag deep in a pile is heard in a
few batches of many, and its silence says little. A tag that answers again was not
carried off: its last estimate returns, and it is localized again.

A tag that still answers but lay where the grasp changed the scene may have moved: its
estimate stays in the map widened by that box (it is somewhere in it, most likely near
where it was) and weighted down as ambiguous, and it is localized again from the reads
heard since that grasp (:class:`~fusebot.rf.streaming.StreamingLocalizer`, fitting afresh
as its reads double). An ok fit replaces the widened one; an ambiguous fit does only
where it is the tighter of the two (one from a few channels may spread a metre, far from
where the tag lies), and the tag is refitted as its reads grow until it is ok: a hopping
reader hears a few channels per move, so a tag's new fit firms up over several moves.
Kept in the map meanwhile, a buried target's tag still draws the search: it may be heard
in one batch of five, and its refit may wait most of an order.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from fusebot.rf import (
    ExcessModel,
    Localization,
    LocalizerConfig,
    Quality,
    SearchVolume,
    TagEstimate,
)
from fusebot.rf.streaming import StreamingLocalizer
from fusebot.robot import RFIDReads

#: Reads a batch must hold (of any tag) before a tag's silence in it counts: a reader that
#: read nothing says nothing about any tag.
MIN_BATCH_READS = 20
#: How unlikely a tag's silence since it was last heard must be, were it still in the pile,
#: before it loses its kernel (a tag where a holding grasp changed the scene loses it at
#: once): its chance to be heard in a batch is the rule of succession's over the batches
#: up to its silence (the scan counts as one it was heard in).
SILENCE_CHANCE = 0.05
#: Reads of a possibly moved tag needed before it is localized again; a fit that did not
#: fix it is tried again once its reads have doubled
#: (:data:`~fusebot.rf.streaming.FRESH_GROWTH`: a few more reads from a look rarely settle
#: what many could not, and refitting on every move cost ~50 ms each).
MIN_RELOCALIZE_READS = 64


@dataclass
class TagTracker:
    """Keeps the tag estimates the map uses in step with the pile as the search changes it.

    Attributes:
        localization: the current estimates (a tag that left the map is not in it).
        volume: where a tag may be, for re-localization.
        config: the localizer's settings, the scan's.
    """

    localization: Localization
    volume: SearchVolume
    config: LocalizerConfig = field(default_factory=LocalizerConfig)
    _silent: dict[str, int] = field(default_factory=dict)
    _hearing: dict[str, tuple[int, int]] = field(default_factory=dict)  # (heard in, batches)
    _silenced: dict[str, TagEstimate] = field(default_factory=dict)  # last estimates
    _moved: StreamingLocalizer = field(init=False)  # the tags a grasp may have moved

    def __post_init__(self) -> None:
        self._moved = StreamingLocalizer(self.volume, config=self.config,
                                         min_reads=MIN_RELOCALIZE_READS, refit_between=False)

    def observe(self, reads: RFIDReads, overburden: ExcessModel | None) -> bool:
        """Reads from moves that changed nothing in the pile (the looks): kept for the tags
        waiting to be localized again, which are tried. Returns whether the estimates
        changed."""
        return self._relocalize(reads, overburden)

    def after_grasp(self, reads: RFIDReads, lower_m: np.ndarray, upper_m: np.ndarray,
                    held: bool, overburden: ExcessModel | None) -> bool:
        """Update after a grasp from the ``reads`` heard since it; ``lower_m``, ``upper_m``
        (3,): the world box the grasp may have changed; ``held``: the gripper held
        something. Returns whether the estimates changed."""
        changed = self._relocalize(reads, overburden)
        if len(reads) < MIN_BATCH_READS:
            return changed
        heard = set(reads.epc.tolist())
        estimates = dict(self.localization.estimates)
        updated = False
        for epc in heard & set(self._silenced):  # it answers: it was not carried off
            estimates[epc], updated = self._silenced.pop(epc), True
            self._moved.restart(epc, reads)
        for epc, est in list(estimates.items()):
            if est.position_m is None:
                continue
            inside = bool(np.all((est.position_m >= lower_m) & (est.position_m <= upper_m)))
            heard_in, batches = self._hearing.get(epc, (1, 1))
            self._hearing[epc] = (heard_in + (epc in heard), batches + 1)
            if epc not in heard:
                self._silent[epc] = self._silent.get(epc, 0) + 1
                if (inside and held) or self._silence_chance(epc) <= SILENCE_CHANCE:
                    self._silenced[epc] = estimates.pop(epc)
                    self._moved.forget(epc)
                    updated = True
                continue
            self._silent[epc] = 0
            if inside:
                estimates[epc], updated = widened(est, lower_m, upper_m), True
                self._moved.restart(epc, reads)
        if updated:
            self.localization = dataclasses.replace(self.localization, estimates=estimates)
            return True
        return changed

    @property
    def dropped(self) -> dict[str, str]:
        """EPC -> why it is out of the map ("silent", until it answers again)."""
        return dict.fromkeys(self._silenced, "silent")

    @property
    def moved(self) -> frozenset[str]:
        """The EPCs a grasp may have moved whose refit is not yet ok."""
        return self._moved.tags

    def _silence_chance(self, epc: str) -> float:
        """The chance that a tag still in the pile stays as silent as ``epc`` has since it
        was last heard: (1 - p)^run, p = (heard in + 1) / (batches before the run + 2)."""
        heard_in, batches = self._hearing[epc]
        run = self._silent[epc]
        return (1.0 - (heard_in + 1) / (batches - run + 2)) ** run

    def _relocalize(self, reads: RFIDReads, overburden: ExcessModel | None) -> bool:
        """Add ``reads`` to each possibly moved tag's and localize those that have enough
        (:data:`MIN_RELOCALIZE_READS`, and twice as many as at the last try); an ok fit
        replaces its widened estimate and ends its refits, an ambiguous one replaces it only
        where it is the tighter of the two (:func:`_spread_m2`): a fit from a few channels
        can spread a metre and lie far off, and would erase what the map knew."""
        if not self._moved.tags:
            return False
        self._moved.overburden = overburden
        fixed = {}
        for epc in self._moved.add(reads.select(np.isin(reads.epc, sorted(self._moved.tags)))):
            est = self._moved.fit(epc).estimate
            if est.quality is Quality.OK or (
                    est.quality is Quality.AMBIGUOUS
                    and _spread_m2(est) < _spread_m2(self.localization.estimates.get(epc))):
                fixed[epc] = est
            if est.quality is Quality.OK:
                self._moved.forget(epc)
        if fixed:
            estimates = self.localization.estimates | fixed
            self.localization = dataclasses.replace(self.localization, estimates=estimates)
        return bool(fixed)


def _spread_m2(estimate: TagEstimate | None) -> float:
    """The total variance of ``estimate``'s position, m^2 (the covariance's trace); infinite
    for none, or one without a position."""
    if estimate is None or estimate.position_m is None:
        return np.inf
    return float(np.trace(estimate.covariance_m2))


def widened(estimate: TagEstimate, lower_m: np.ndarray, upper_m: np.ndarray) -> TagEstimate:
    """``estimate`` of a tag that may have moved anywhere in the box ``lower_m``..``upper_m``
    (3,), meters: where it was, its covariance grown by the box's (a uniform spread,
    width^2 / 12 per axis), and ambiguous."""
    box_m2 = np.diag((np.asarray(upper_m) - np.asarray(lower_m)) ** 2 / 12.0)
    return dataclasses.replace(estimate, covariance_m2=estimate.covariance_m2 + box_m2,
                               quality=Quality.AMBIGUOUS)
