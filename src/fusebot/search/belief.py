"""What the search believes of the workspace, and the few ways the loop changes it.

One :class:`SearchBelief` owns the visual map, the observed surface, the tags' estimates
(kept in step with the pile by :class:`~fusebot.search.rf_tracking.TagTracker`) and the
distribution of the targets still to find. Each operation leaves them consistent with
one another: a frame reaches the visual map and the surface, and the distribution is
rebuilt from both; reads reach the tag estimates, and the distribution follows. A search
without RF has a belief that was given no reads and ignores those it is handed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fusebot.geometry import Workspace
from fusebot.mapping import NO_ROOM, TagBodyModel
from fusebot.perception import update_surface
from fusebot.policy import SearchMaps
from fusebot.rf import LocalizerConfig, Overburden
from fusebot.robot import RFIDReads, RGBDFrame
from fusebot.search.rf_tracking import TagTracker
from fusebot.search.scan import RFVisualMapping, Scan, grid_volume, map_scan, remap
from fusebot.task import TagDatabase, TargetDescription


@dataclass
class SearchBelief:
    """The search's map of the workspace and of where its targets may be.

    Attributes:
        mapping: the visual map, the tag estimates, the surface and the distribution.
        database: the tagged items' records, for the tags' kernels.
        targets: the targets still to find, in the order's order.
        tracker: the tags' estimates as the pile changes; None for a search without RF.
    """

    mapping: RFVisualMapping
    database: TagDatabase
    targets: list[TargetDescription]
    tracker: TagTracker | None

    @classmethod
    def from_scan(cls, scan: Scan, workspace: Workspace, database: TagDatabase,
                  targets: Sequence[TargetDescription], voxel_size_m: float,
                  localizer: LocalizerConfig, bodies: TagBodyModel | None,
                  uses_rf: bool) -> SearchBelief:
        """The belief after the scan (:func:`~fusebot.search.scan.map_scan`); without
        ``uses_rf`` the scan's reads are left out, as if none had been heard."""
        if not uses_rf:
            scan = Scan(scan.frames, RFIDReads.empty())
        mapping = map_scan(scan, workspace, database, list(targets), voxel_size_m, localizer,
                           bodies)
        tracker = (TagTracker(mapping.localization, grid_volume(mapping.occupancy.grid),
                              localizer) if uses_rf else None)
        return cls(mapping, database, list(targets), tracker)

    @property
    def maps(self) -> SearchMaps:
        """What a policy reads to choose its looks."""
        return SearchMaps(self.mapping.occupancy, self.mapping.visual, self.mapping.surface)

    @property
    def no_room(self) -> bool:
        """No target still to find has room anywhere the map leaves unexplained
        (:data:`~fusebot.mapping.NO_ROOM`)."""
        return self.mapping.occupancy.room < NO_ROOM

    def add_frame(self, frame: RGBDFrame) -> None:
        """A look's frame: into the visual map and the surface, the distribution rebuilt."""
        self.mapping.visual.integrate([frame])
        self._rebuild(frame)

    def add_overview(self, frame: RGBDFrame) -> None:
        """A frame over the whole workspace, taken to find a target that moved: into the
        visual map (the surface and the distribution follow at the next rebuild)."""
        self.mapping.visual.integrate([frame])

    def hear(self, reads: RFIDReads) -> bool:
        """Reads from moves that changed nothing in the pile; returns whether the tag
        estimates, and so the distribution, changed."""
        if self.tracker is None or not self.tracker.observe(reads, self._overburden()):
            return False
        self._rebuild()
        return True

    def after_grasp(self, frame: RGBDFrame, lower_m: np.ndarray, upper_m: np.ndarray,
                    reads: RFIDReads, held: bool) -> None:
        """A grasp changed the box ``lower_m``..``upper_m`` (3,), world meters: ``frame``,
        taken over it after the grasp, replaces the visual map there and reaches the
        surface, and then the ``reads`` heard since update the tags against the pile as it
        is now (``held``: the gripper held something). The distribution is rebuilt by
        :meth:`retarget`, once the targets left are known."""
        self.mapping.visual.local_update([frame], lower_m, upper_m)
        self.mapping = dataclasses.replace(
            self.mapping, surface=update_surface(self.mapping.surface, frame))
        if self.tracker is not None:
            self.tracker.after_grasp(reads, lower_m, upper_m, held, self._overburden())

    def retarget(self, targets: Sequence[TargetDescription]) -> None:
        """The distribution of ``targets`` (those still to find), from the maps and the
        tags as they are now."""
        self.targets = list(targets)
        self._rebuild()

    def _rebuild(self, frame: RGBDFrame | None = None) -> None:
        """The distribution again, from the maps (``frame`` into the surface first, if
        given) and the tags as the tracker has them."""
        localization = self.tracker.localization if self.tracker else None
        self.mapping = remap(self.mapping, self.database, self.targets, frame, localization)

    def _overburden(self) -> Overburden:
        return Overburden(self.mapping.surface)
