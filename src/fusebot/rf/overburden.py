"""The items over a buried tag: the extra delay its backscatter picks up through them.

An RF-transparent item slows the wave: a path through thickness ``t`` of material with
refractive index ``n`` is ``(n - 1) t`` longer, electrically, than through air. A
free-space model reads that as range; since slant paths cross more of the pile than the
vertical one, a buried tag is misplaced, mostly in height (paper Sec. IV-B localizes
through occlusions; on our piles free space puts buried tags 1.7 cm too high on average).

The camera sees the pile's top surface, not what lies inside it. So every path is charged
the length it runs under the observed surface, at an *effective* index ``n_eff``: about
``1 + (n - 1) x`` the fraction of the pile under its surface that is material rather than
air. ``n_eff`` is a property of a class of piles (cloth, plastic, cardboard, with their
voids), calibrated once on piles whose tags are known, the way a reader's cable delay is:
``benchmarks/calibrate_overburden.py``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from fusebot.perception import HeightMap
from fusebot.validation import InputError

#: Effective refractive index under the pile's surface, calibrated by
#: ``benchmarks/calibrate_overburden.py --seed 1 --tags 80`` on piles the benchmark never
#: scores: p90 3.80 / 2.46 / 1.76 / 2.83 / 4.56 cm at 1.0 / 1.05 / 1.10 / 1.15 / 1.20
#: (docs/rf.md).
EFFECTIVE_INDEX = 1.10


class ExcessModel(Protocol):
    """What the localizer asks of a model of the items over a tag. :class:`Overburden` is
    the searcher's (the camera's surface); another model of the pile's interior, or a
    benchmark's oracle, plugs into :func:`~fusebot.rf.localize_tag` the same way."""

    @property
    def top_m(self) -> float:
        """Height above which no tag lies, meters (the hologram searches no higher)."""
        ...

    def excess_path_m(
        self, tag_m: np.ndarray, antenna_m: np.ndarray, with_gradient: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """(M,) one-way extra electrical length, meters, of the paths from (3,) ``tag_m`` to
        the (M, 3) ``antenna_m``, and with ``with_gradient`` its (M, 3) derivative with
        respect to ``tag_m``."""
        ...


@dataclass(frozen=True)
class Overburden:
    """The pile's top surface and the effective index of what lies under it.

    Attributes:
        surface: top surface over the workspace, world frame, meters, no NaN (see
            :func:`fusebot.perception.top_surface`).
        effective_index: ``n_eff`` (module doc), >= 1.
        samples: heights sampled along each path from the tag up to the surface's top.
        softness_m: the inside/outside test is a logistic of (surface - path height) with
            this scale, so the excess path is smooth in the tag's position.
    """

    surface: HeightMap
    effective_index: float = EFFECTIVE_INDEX
    samples: int = 16
    softness_m: float = 0.005

    def __post_init__(self) -> None:
        if not self.effective_index >= 1.0:
            raise InputError(f"effective_index: must be >= 1, got {self.effective_index}")
        if not np.all(np.isfinite(self.surface.height_m)):
            raise InputError("surface: height_m must be finite everywhere (fill unseen cells)")
        if self.samples < 1:
            raise InputError(f"samples: must be >= 1, got {self.samples}")

    @property
    def top_m(self) -> float:
        """Height of the pile's highest point, meters."""
        return float(self.surface.height_m.max())

    def _bilinear(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear surface height at world ``x``, ``y`` (same shape; the edge value held
        outside the map) and its gradient, shape ``x.shape + (2,)``, d/dx and d/dy."""
        s = self.surface
        grid = s.height_m.astype(float)
        shape = np.array(grid.shape)
        coords = np.stack([(y - s.origin_m[1]) / s.cell_m - 0.5,
                           (x - s.origin_m[0]) / s.cell_m - 0.5], axis=-1)
        inside = (coords > 0) & (coords < shape - 1)
        coords = np.clip(coords, 0, shape - 1)
        corner = np.minimum(np.floor(coords).astype(int), np.maximum(shape - 2, 0))
        frac = coords - corner
        r0, c0 = corner[..., 0], corner[..., 1]
        r1, c1 = np.minimum(r0 + 1, shape[0] - 1), np.minimum(c0 + 1, shape[1] - 1)
        fr, fc = frac[..., 0], frac[..., 1]
        h00, h01, h10, h11 = grid[r0, c0], grid[r0, c1], grid[r1, c0], grid[r1, c1]
        bottom, top = h00 + fc * (h01 - h00), h10 + fc * (h11 - h10)
        d_row = (top - bottom) * inside[..., 0]
        d_col = ((1 - fr) * (h01 - h00) + fr * (h11 - h10)) * inside[..., 1]
        return bottom + fr * (top - bottom), np.stack([d_col, d_row], axis=-1) / s.cell_m

    def excess_path_m(
        self, tag_m: np.ndarray, antenna_m: np.ndarray, with_gradient: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """(M,) one-way extra electrical length, meters, of the straight paths from (3,)
        ``tag_m`` to each of the (M, 3) ``antenna_m`` (antennas above the tag), and, with
        ``with_gradient``, its (M, 3) derivative with respect to ``tag_m``.

        Each path is sampled at ``samples`` heights ``z_k`` evenly spaced from the tag up to
        the pile's top ``T``; the length under the surface is the sum over the samples of
        logistic((h(q_k) - z_k) / softness) dz |seg| / rise, ``q_k`` the path's (x, y) at
        ``z_k``, dz = (T - tag z) / samples.
        """
        top, n = self.top_m, self.samples
        seg = antenna_m - tag_m
        rise = np.maximum(seg[:, 2], 1e-6)
        if top <= tag_m[2] or self.effective_index == 1.0:
            zero = np.zeros(len(antenna_m))
            return (zero, np.zeros((len(antenna_m), 3))) if with_gradient else zero
        u = (np.arange(n) + 0.5) / n  # (K,) sample position between the tag and the top
        depth = top - tag_m[2]
        z = tag_m[2] + u * depth
        frac = u[None, :] * depth / rise[:, None]  # (M, K) fraction of the segment
        qx = tag_m[0] + frac * seg[:, 0, None]
        qy = tag_m[1] + frac * seg[:, 1, None]
        h, grad_h = self._bilinear(qx, qy)
        under = 1.0 / (1.0 + np.exp(-(h - z[None, :]) / self.softness_m))
        length = np.linalg.norm(seg, axis=1)
        slant = length / rise
        scale = (self.effective_index - 1.0) * depth / n
        excess = scale * under.sum(axis=1) * slant
        if not with_gradient:
            return excess
        # d/d tag of: the logistic's argument g_k, the slant factor and the depth.
        d_under = under * (1 - under) / self.softness_m  # (M, K)
        d_frac_dz = u[None, :] * (top - antenna_m[:, 2, None]) / rise[:, None] ** 2
        d_g = np.empty(h.shape + (3,))
        d_g[..., :2] = grad_h * (1 - frac)[..., None]
        d_g[..., 2] = (grad_h * seg[:, None, :2]).sum(axis=-1) * d_frac_dz - (1 - u)[None, :]
        d_slant = -seg / (length * rise)[:, None]
        d_slant[:, 2] += length / rise**2
        gradient = scale * (
            (d_under[..., None] * d_g).sum(axis=1) * slant[:, None]
            + under.sum(axis=1)[:, None] * d_slant
        )
        gradient[:, 2] -= excess / depth
        return excess, gradient
