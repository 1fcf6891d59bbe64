"""Tag estimates that keep up with a live reader: updated as reads stream in.

A batch localization (:func:`~fusebot.rf.localize.localize_tags`) searches each tag's
whole volume afresh: a hologram over a grid, fits from its best peaks, restarts. As reads
arrive a few at a time, most of that search would find the same basin again. So a tag is
fitted afresh (:func:`~fusebot.rf.localize.fit_tag`) when it first has enough reads and
again whenever its reads have grown by :data:`FRESH_GROWTH` since, and in between each
update refits from its last fit on all its reads
(:func:`~fusebot.rf.localize.refit_tag`): one robust fit, no search. Fresh fits come
ever rarer (a tag's reads double a few times in a scan), so the update that a stream
mostly pays for is the refit.

Without the refits between (``refit_between=False``) it is the schedule of a tag that may
have moved during a search (:class:`~fusebot.search.rf_tracking.TagTracker`): its reads
gathered from where it may have moved (:meth:`StreamingLocalizer.restart`), and fitted
afresh only once there are enough and again as they double.
"""

from __future__ import annotations

import time

import numpy as np

from fusebot.rf.config import LocalizerConfig
from fusebot.rf.estimate import Localization, Quality, SearchVolume, TagEstimate
from fusebot.rf.localize import MIN_READS, TagFit, fit_tag, offset_groups, refit_tag
from fusebot.rf.overburden import ExcessModel
from fusebot.robot import RFIDReads
from fusebot.task import TagDatabase

#: A tag is fitted afresh once its reads have grown by this factor since its last fresh fit.
FRESH_GROWTH = 2.0


class StreamingLocalizer:
    """Localizes every tag heard, updating a tag's estimate each time :meth:`add` brings
    reads of it. Arguments as :func:`~fusebot.rf.localize.localize_tags`', and:

    Args:
        min_reads: reads a tag needs for a fresh fit (below, a stream fits anyway and says
            it failed; without refits between, the tag waits).
        refit_between: refit from the last fit on every update between fresh fits (a
            stream); False: only the fresh fits, each once the reads have grown by
            :data:`FRESH_GROWTH`, a tag not updated in between.

    Attributes:
        overburden: the items over the tags, for the updates to come (may be replaced as
            the pile changes).
        update_cpu_s: the CPU time of every tag update so far, seconds (fresh fits and
            refits alike), for benchmarks.
        fresh_fits: how many of those updates were fresh fits.
    """

    def __init__(self, volume: SearchVolume, database: TagDatabase | None = None,
                 config: LocalizerConfig | None = None, overburden: ExcessModel | None = None,
                 calibrated: bool = False, per_visit: bool = False,
                 min_reads: int = MIN_READS, refit_between: bool = True) -> None:
        self.volume, self.database = volume, database
        self.config = config or LocalizerConfig()
        self.overburden = overburden
        self.min_reads, self.refit_between = min_reads, refit_between
        self._grouping = {"calibrated": calibrated, "per_visit": per_visit}
        self._reads: dict[str, list[RFIDReads]] = {}
        self._fits: dict[str, TagFit] = {}
        self._fresh_at: dict[str, int] = {}  # reads of the tag at its last fresh fit
        self._restarted: set[str] = set()  # tags restarted and not updated since
        self.update_cpu_s: list[float] = []
        self.fresh_fits = 0

    def add(self, reads: RFIDReads) -> list[str]:
        """Take ``reads`` (any tags, any order) and update the estimate of every tag they
        hold or that was restarted since its last update, where it is due; returns the
        updated tags' EPCs."""
        updated = []
        for epc in sorted(set(reads.epc.tolist()) | self._restarted):
            self._reads.setdefault(epc, []).append(reads.select(reads.epc == epc))
            t0 = time.process_time()
            fit = self._update(epc)
            if fit is None:
                continue
            self._fits[epc] = fit
            self._restarted.discard(epc)
            self.update_cpu_s.append(time.process_time() - t0)
            updated.append(epc)
        return updated

    def restart(self, epc: str, reads: RFIDReads) -> None:
        """Localize ``epc`` afresh from its reads in ``reads`` and those :meth:`add` brings
        after them (its earlier reads and fits forgotten), at the next :meth:`add`."""
        self.forget(epc)
        self._reads[epc] = [reads.select(reads.epc == epc)]
        self._restarted.add(epc)

    def forget(self, epc: str) -> None:
        """Drop ``epc``: its reads, its fit and its estimate."""
        for kept in (self._reads, self._fits, self._fresh_at):
            kept.pop(epc, None)
        self._restarted.discard(epc)

    @property
    def tags(self) -> frozenset[str]:
        """The EPCs whose reads are kept."""
        return frozenset(self._reads)

    def fit(self, epc: str) -> TagFit | None:
        """``epc``'s last fit, or None before its first."""
        return self._fits.get(epc)

    def _update(self, epc: str) -> TagFit | None:
        mine = RFIDReads.concatenate(self._reads[epc])
        self._reads[epc] = [mine]
        n = len(mine)
        args = (mine.antenna_m, mine.frequency_hz, mine.phase_rad, self.volume)
        kwargs = {"epc": epc, "config": self.config, "overburden": self.overburden,
                  "offset_group": offset_groups(mine, **self._grouping)}
        previous = self._fits.get(epc)
        try:
            if epc in self._fresh_at and n < FRESH_GROWTH * self._fresh_at[epc]:
                if not self.refit_between:
                    return None
                if previous is not None and previous.x is not None:
                    return refit_tag(*args, previous, **kwargs)
            if n >= self.min_reads:
                self._fresh_at[epc] = n
                self.fresh_fits += 1
            elif not self.refit_between:
                return None
            return fit_tag(*args, **kwargs)
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as error:
            return TagFit(TagEstimate(epc, None, None, float("nan"), n, Quality.FAILED,
                                      reason=str(error)))

    @property
    def localization(self) -> Localization:
        """The estimates now, as :func:`~fusebot.rf.localize.localize_tags` gives them."""
        estimates = {epc: fit.estimate for epc, fit in sorted(self._fits.items())}
        unknown = tuple(e for e in estimates if self.database is not None
                        and e not in self.database)
        return Localization(estimates, unknown)
