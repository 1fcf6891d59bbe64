"""Pictures a person can open: contact sheets of camera frames."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure


def subplots(nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] | None = None,
             layout: str | None = None, **kwargs: Any) -> tuple[Figure, Any]:
    """A figure and its axes as ``pyplot.subplots`` gives them (``kwargs`` its), made
    outside pyplot: drawing never switches the caller's backend (a notebook's stays its
    own) and the figure is freed with its last reference."""
    fig = Figure(figsize=figsize, layout=layout)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def save_contact_sheet(
    images: Sequence[np.ndarray],
    path: Path,
    titles: Sequence[str] | None = None,
    cmap: str | None = None,
    colorbar_label: str | None = None,
    cols: int = 4,
) -> Path:
    """Write ``images`` (each (H, W) or (H, W, 3)) side by side as one PNG at ``path``.

    Scalar images share one color scale (NaN drawn black) with an optional colorbar.
    """
    rows = -(-len(images) // cols)
    fig, axes = subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    scalar = images[0].ndim == 2
    vmin = vmax = None
    if scalar:
        finite = np.concatenate([im[np.isfinite(im)].ravel() for im in images])
        vmin, vmax = np.percentile(finite, [1, 99]) if finite.size else (0.0, 1.0)
    mappable = None
    colormap = matplotlib.colormaps[cmap].with_extremes(bad="black") if cmap else None
    for k, ax in enumerate(axes.flat):
        ax.axis("off")
        if k >= len(images):
            continue
        mappable = ax.imshow(images[k], cmap=colormap, vmin=vmin, vmax=vmax,
                             interpolation="nearest")
        if titles:
            ax.set_title(titles[k], fontsize=8)
    if scalar and colorbar_label and mappable is not None:
        fig.colorbar(mappable, ax=axes, shrink=0.8, label=colorbar_label)
    return _save(fig, path, dpi=110)


def _save(fig, path: Path, dpi: int) -> Path:
    """Write ``fig`` as PNG at ``path`` (folders created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path


def label_image(labels: np.ndarray) -> np.ndarray:
    """(H, W, 3) float colors for an (H, W) int label image; -1 (background) is black."""
    rng = np.random.default_rng(7)
    palette = rng.uniform(0.2, 1.0, size=(int(labels.max(initial=0)) + 2, 3))
    out = palette[labels + 1]
    out[labels < 0] = 0.0
    return out


def save_map_figure(
    occupancy,
    path: Path,
    tags_m: Sequence[np.ndarray] = (),
    truth_m: np.ndarray | None = None,
    areas: Sequence = (),
) -> Path:
    """Paper Fig. 3 (a)-(d) for an :class:`fusebot.mapping.OccupancyMap`: visual
    uncertainty, RF kernels, fused map and occupancy distribution as top-down projections
    (mean over height; the distribution summed), plus a side (x-z) slice of the
    distribution through its most likely voxel. Localized tags are drawn as white
    crosses, candidate areas as numbered circles (best first), and ``truth_m`` (the
    target, ground truth, when known) as a green star.
    """
    g = occupancy.grid
    x0, y0, z0 = g.origin_m
    x1, y1, z1 = np.asarray(g.origin_m) + np.asarray(g.shape) * g.voxel_size_m
    P = occupancy.probability
    top = [("a) visual uncertainty C (mean over z)", occupancy.visual.mean(axis=2), "magma"),
           ("b) RF R = -C F, F: a tagged item fills it (min over z)", occupancy.rf.min(axis=2),
            "Blues_r"),
           ("c) RF-Visual C + R (mean over z)", occupancy.fused.mean(axis=2), "magma"),
           ("d) occupancy distribution (sum over z)", P.sum(axis=2), "jet")]
    fig, axes = subplots(1, 5, figsize=(24, 4.4), layout="constrained")  # bars clear
    for ax, (title, img, cmap) in zip(axes[:4], top, strict=True):
        im = ax.imshow(img.T, origin="lower", extent=(x0, x1, y0, y1), cmap=cmap)
        fig.colorbar(im, ax=ax, shrink=0.8)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        for t in tags_m:
            ax.plot(t[0], t[1], "wx", ms=8, mew=2)
        for rank, a in enumerate(areas[:5], start=1):
            ax.plot(a.center_m[0], a.center_m[1], "o", mfc="none", mec="cyan", ms=14)
            ax.text(a.center_m[0], a.center_m[1], str(rank), color="cyan", ha="center",
                    va="center", fontsize=8)
        if truth_m is not None:
            ax.plot(truth_m[0], truth_m[1], "*", color="lime", ms=14, mec="black")
    iy = int(np.unravel_index(np.argmax(P), P.shape)[1])
    ax = axes[4]
    im = ax.imshow(P[:, iy, :].T, origin="lower", extent=(x0, x1, z0, z1), cmap="jet",
                   aspect="auto")
    fig.colorbar(im, ax=ax, shrink=0.8)
    ax.set_title(f"side slice y = {y0 + (iy + 0.5) * g.voxel_size_m:+.3f} m", fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    return _save(fig, path, dpi=100)


def save_step_figure(index: int, view, choice, path: Path, truth_xy_m=None) -> Path:
    """One extraction step (paper Fig. 2 and 4): the work-area view with its masks and the
    chosen grasp, the occupancy distribution summed over height over the same area, and
    every mask's score (the chosen one highlighted). ``truth_xy_m``: the targets' true
    (x, y) positions, (2,) or (K, 2) meters, starred (None: no star)."""
    hm = view.heightmap
    H, W = hm.height_m.shape
    extent = (hm.origin_m[0], hm.origin_m[0] + W * hm.cell_m,
              hm.origin_m[1], hm.origin_m[1] + H * hm.cell_m)
    fig, axes = subplots(1, 3, figsize=(17, 4.8), gridspec_kw={"width_ratios": [1, 1, 0.8]})
    ax = axes[0]
    ax.imshow(hm.rgb, origin="lower", extent=extent)
    labels_img = view.labels
    edges = (np.diff(labels_img, axis=0, prepend=0) != 0) | (
        np.diff(labels_img, axis=1, prepend=0) != 0
    )
    overlay = np.zeros((H, W, 4))
    overlay[edges & (view.labels > 0)] = (1, 1, 1, 0.9)
    ax.imshow(overlay, origin="lower", extent=extent)
    x, y, _ = choice.command.position_m
    dx = np.cos(choice.command.yaw_rad) * choice.command.opening_m / 2
    dy = np.sin(choice.command.yaw_rad) * choice.command.opening_m / 2
    ax.plot([x - dx, x + dx], [y - dy, y + dy], "-", color="yellow", lw=3)
    ax.plot([x - dx, x + dx], [y - dy, y + dy], "o", color="yellow", ms=6)
    kind = "target" if choice.kind == "target" else f"mask {choice.mask}"
    ax.set_title(f"step {index + 1}: grasp {kind} (quality {choice.grasp_quality:.2f})", fontsize=9)
    ax = axes[1]
    occ = view.occupancy
    g = occ.grid
    gx1 = g.origin_m[0] + g.shape[0] * g.voxel_size_m
    gy1 = g.origin_m[1] + g.shape[1] * g.voxel_size_m
    im = ax.imshow(occ.probability.sum(axis=2).T, origin="lower", cmap="jet",
                   extent=(g.origin_m[0], gx1, g.origin_m[1], gy1))
    fig.colorbar(im, ax=ax, shrink=0.8)
    ax.plot([extent[0], extent[1], extent[1], extent[0], extent[0]],
            [extent[2], extent[2], extent[3], extent[3], extent[2]], "w--", lw=1)
    ax.plot(x, y, "x", color="yellow", ms=10, mew=3)
    if truth_xy_m is not None:  # (2,) one target, or (K, 2) an order's
        xy = np.atleast_2d(truth_xy_m)
        ax.plot(xy[:, 0], xy[:, 1], "*", color="lime", ms=14, mec="black", ls="none")
    ax.set_title("occupancy distribution (sum over z); stars: targets (truth)", fontsize=9)
    ax = axes[2]
    labels = sorted(choice.scores)
    values = [choice.scores[m] for m in labels]
    colors = ["tab:orange" if m == choice.mask else "tab:blue" for m in labels]
    ax.bar([str(m) for m in labels], values, color=colors)
    ax.set_xlabel("mask")
    ax.set_ylabel("score s_i (Eq. 1)")
    ax.set_title("mask scores" if labels else "target visible: no scoring", fontsize=9)
    for a in axes[:2]:
        a.set_xlabel("x (m)")
        a.set_ylabel("y (m)")
    return _save(fig, path, dpi=90)


def save_tag_figure(antenna_m: np.ndarray, estimates: Sequence, path: Path,
                    volume_m: tuple | None = None) -> Path:
    """The antenna's path and every tag's estimate, from above (x-y) and from the side
    (x-z): each estimate a dot with its 2-std ellipse in that plane (from its covariance),
    green when ``ok``, orange when ``ambiguous`` (an unobservable direction's ellipse runs
    off the search volume, drawn as ``volume_m``: (lower, upper) corners, m), labelled by
    its EPC's last four characters.

    Args:
        antenna_m: (N, 3) the antenna's positions, world frame, meters.
        estimates: :class:`~fusebot.rf.TagEstimate` of the tags.
    """
    from matplotlib.patches import Ellipse, Rectangle

    fig, axes = subplots(1, 2, figsize=(12, 5.5), layout="constrained")
    for ax, (i, j), name in zip(axes, [(0, 1), (0, 2)], ["from above", "from the side"],
                                strict=True):
        ax.plot(antenna_m[:, i], antenna_m[:, j], "-", color="gray", lw=1, label="antenna")
        if volume_m is not None:
            lo, hi = np.asarray(volume_m[0]), np.asarray(volume_m[1])
            ax.add_patch(Rectangle((lo[i], lo[j]), hi[i] - lo[i], hi[j] - lo[j], fill=False,
                                   ls="--", ec="black", lw=0.8, label="search volume"))
        for est in estimates:
            if est.position_m is None:
                continue
            color = "tab:green" if est.quality.value == "ok" else "tab:orange"
            p = np.asarray(est.position_m)
            ax.plot(p[i], p[j], "o", color=color, ms=5)
            ax.annotate(est.epc[-4:], (p[i], p[j]), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
            if est.covariance_m2 is not None:
                cov = np.asarray(est.covariance_m2)[np.ix_([i, j], [i, j])]
                w, v = np.linalg.eigh(cov)
                w = np.sqrt(np.clip(w, 0.0, None))
                angle = float(np.degrees(np.arctan2(v[1, 1], v[0, 1])))
                ax.add_patch(Ellipse((p[i], p[j]), 4 * w[1], 4 * w[0], angle=angle,
                                     fill=False, ec=color, lw=1))
        corners = [antenna_m] if volume_m is None else [antenna_m, np.asarray(volume_m)]
        span = np.concatenate(corners)[:, [i, j]]
        lo, hi = span.min(axis=0) - 0.05, span.max(axis=0) + 0.05
        ax.set_xlim(lo[0], hi[0])  # the view the scan and the volume need; an
        ax.set_ylim(lo[1], hi[1])  # unobservable direction's ellipse runs off it
        ax.set_aspect("equal")
        ax.set_xlabel("xyz"[i] + " (m)")
        ax.set_ylabel("xyz"[j] + " (m)")
        ax.set_title(f"{name}: tags (2-std ellipses; green ok, orange ambiguous)", fontsize=9)
    axes[0].legend(loc="best", fontsize=8)
    return _save(fig, path, dpi=110)


def save_hidden_items_figure(
    colors: np.ndarray, heights_m: np.ndarray, extent_m: tuple[float, float, float, float],
    hidden: Sequence[tuple[np.ndarray, float, str]], path: Path, title: str = "",
) -> Path:
    """A world's piles from straight above with every item its piles were built to hide
    marked: ``colors`` (X, Y, 3) the color each cell shows, shaded by ``heights_m`` (X, Y);
    ``extent_m`` (x_min, x_max, y_min, y_max); ``hidden``: per hidden item, its (2,) xy
    (m), its visible fraction from the scan and its name (the target's starts with
    "target", starred). Occluded items are ringed white, the others grey."""
    top = max(float(heights_m.max()), 1e-3)
    shade = np.where(heights_m > 0, 0.55 + 0.45 * np.clip(heights_m / top, 0, 1), 1.0)
    image = np.clip(colors * shade[..., None], 0, 1).transpose(1, 0, 2)
    fig, ax = subplots(figsize=(7, 7 * (extent_m[3] - extent_m[2])
                                    / (extent_m[1] - extent_m[0]) + 0.6))
    ax.imshow(image, origin="lower", extent=extent_m, interpolation="nearest")
    for xy, fraction, name in hidden:
        occluded = fraction <= 0.02
        ax.scatter(*xy, s=260, facecolors="none", linewidths=2,
                   edgecolors="white" if occluded else "0.5")
        if name.startswith("target"):
            ax.scatter(*xy, marker="*", s=180, color="red", edgecolors="white", zorder=3)
        ax.annotate(f"{name}\n{fraction:.0%} shows", xy, xytext=(9, 9), fontsize=7,
                    textcoords="offset points", color="white")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or "hidden items (ringed white: occluded; star: the target)",
                 fontsize=9)
    return _save(fig, path, dpi=110)
