"""RF during the search (beyond the paper, which localizes the tags once, after the scan).

The reader keeps reading on every move after the scan. After each grasp a tag that no
longer answers has most likely left the pile with the gripper, so its kernel goes: the
region under it must not stay "occupied by a tagged item" once that item is in the bin. A
tag that still answers but lay where the grasp changed the scene may have moved: it is
localized again from the reads heard since that grasp and left out of the map until they
give a position. An ambiguous position goes back into the map (weighted down and widened
by its covariance, as after the scan) and is refitted as its reads grow until it is ok: a
hopping reader hears a few channels per move, so a tag's new fit firms up over several
moves.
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
    localize_tag,
    offset_groups,
)
from fusebot.robot import RFIDReads

#: Reads a batch must hold (of any tag) before a tag's silence in it counts: a reader that
#: read nothing says nothing about any tag.
MIN_BATCH_READS = 20
#: Grasps after which a tag must stay silent to lose its kernel when it did not lie where
#: the grasp changed the scene (one, when it did and the gripper held something).
SILENT_GRASPS = 2
#: Reads of a possibly moved tag needed before it is localized again.
MIN_RELOCALIZE_READS = 64
#: A fit that did not fix a moved tag is tried again once its reads have grown by this
#: factor (a few more reads from a look rarely settle what many could not: without it
#: the same tag was refitted on every move, ~50 ms each).
REFIT_GROWTH = 2.0


@dataclass
class TagTracker:
    """Keeps the tag estimates the map uses in step with the pile as the search changes it.

    Attributes:
        localization: the current estimates (a tag that left the map is not in it).
        volume: where a tag may be, for re-localization.
        config: the localizer's settings, the scan's.
        dropped: EPC -> why it left the map ("silent" or "moved, not yet re-localized").
    """

    localization: Localization
    volume: SearchVolume
    config: LocalizerConfig = field(default_factory=LocalizerConfig)
    dropped: dict[str, str] = field(default_factory=dict)
    _silent: dict[str, int] = field(default_factory=dict)
    _moved: dict[str, list[RFIDReads]] = field(default_factory=dict)
    _tried_reads: dict[str, int] = field(default_factory=dict)

    def observe(self, reads: RFIDReads, overburden: ExcessModel | None) -> bool:
        """Reads from moves that changed nothing in the pile (the looks): kept for the tags
        waiting to be localized again, which are tried. Returns whether the estimates
        changed."""
        return self._relocalize(reads, overburden)

    def after_grasp(self, reads: RFIDReads, lower_m: np.ndarray, upper_m: np.ndarray,
                    held: bool, overburden: ExcessModel | None) -> bool:  # fmt: skip
        """Update after a grasp from the ``reads`` heard since it; ``lower_m``, ``upper_m``
        (3,): the world box the grasp may have changed; ``held``: the gripper held
        something. Returns whether the estimates changed."""
        changed = self._relocalize(reads, overburden)
        if len(reads) < MIN_BATCH_READS:
            return changed
        heard = set(reads.epc.tolist())
        estimates = dict(self.localization.estimates)
        for epc, est in self.localization.estimates.items():
            if est.position_m is None:
                continue
            inside = bool(np.all((est.position_m >= lower_m) & (est.position_m <= upper_m)))
            if epc not in heard:
                self._silent[epc] = self._silent.get(epc, 0) + 1
                if (inside and held) or self._silent[epc] >= SILENT_GRASPS:
                    del estimates[epc]
                    self.dropped[epc] = "silent"
            elif inside:
                self._silent[epc] = 0
                del estimates[epc]
                self.dropped[epc] = "moved, not yet re-localized"
                self._moved[epc] = [reads.select(reads.epc == epc)]
                self._tried_reads.pop(epc, None)
            else:
                self._silent[epc] = 0
        if len(estimates) != len(self.localization.estimates):
            self.localization = dataclasses.replace(self.localization, estimates=estimates)
            return True
        return changed

    def _relocalize(self, reads: RFIDReads, overburden: ExcessModel | None) -> bool:
        """Add ``reads`` to each possibly moved tag's and localize those that have enough
        (at least :data:`MIN_RELOCALIZE_READS`, and :data:`REFIT_GROWTH` times as many as
        at the last try); a fit with a position (ok or ambiguous) returns the tag to the
        map, and an ok one ends its refits."""
        fixed = {}
        for epc, batches in list(self._moved.items()):
            batches.append(reads.select(reads.epc == epc))
            mine = RFIDReads.concatenate(batches)
            needed = max(MIN_RELOCALIZE_READS, REFIT_GROWTH * self._tried_reads.get(epc, 0))
            if len(mine) < needed:
                continue
            self._tried_reads[epc] = len(mine)
            est = localize_tag(mine.antenna_m, mine.frequency_hz, mine.phase_rad, self.volume,
                               epc, self.config, overburden=overburden,
                               offset_group=offset_groups(mine))  # fmt: skip
            if est.quality in (Quality.OK, Quality.AMBIGUOUS):
                fixed[epc] = est
                self.dropped.pop(epc, None)
            if est.quality is Quality.OK:
                del self._moved[epc], self._tried_reads[epc]
        if fixed:
            estimates = self.localization.estimates | fixed
            self.localization = dataclasses.replace(self.localization, estimates=estimates)
        return bool(fixed)
