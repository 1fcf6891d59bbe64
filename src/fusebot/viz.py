"""Pictures a person can open: contact sheets of camera frames."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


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
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    scalar = images[0].ndim == 2
    vmin = vmax = None
    if scalar:
        finite = np.concatenate([im[np.isfinite(im)].ravel() for im in images])
        vmin, vmax = np.percentile(finite, [1, 99]) if finite.size else (0.0, 1.0)
    mappable = None
    colormap = plt.get_cmap(cmap).with_extremes(bad="black") if cmap else None
    for k, ax in enumerate(axes.flat):
        ax.axis("off")
        if k >= len(images):
            continue
        mappable = ax.imshow(images[k], cmap=colormap, vmin=vmin, vmax=vmax,
                             interpolation="nearest")  # fmt: skip
        if titles:
            ax.set_title(titles[k], fontsize=8)
    if scalar and colorbar_label and mappable is not None:
        fig.colorbar(mappable, ax=axes, shrink=0.8, label=colorbar_label)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def label_image(labels: np.ndarray) -> np.ndarray:
    """(H, W, 3) float colors for an (H, W) int label image; -1 (background) is black."""
    rng = np.random.default_rng(7)
    palette = rng.uniform(0.2, 1.0, size=(int(labels.max(initial=0)) + 2, 3))
    out = palette[labels + 1]
    out[labels < 0] = 0.0
    return out
