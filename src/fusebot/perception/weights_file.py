"""Reading a learned model's weights: a NumPy ``.npz`` of plain arrays (never code, loaded
with ``allow_pickle=False``) that names the features the model was fitted on."""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import TypeVar

import numpy as np

from fusebot.validation import InputError

Model = TypeVar("Model")


def model_at(load: Callable[[Path], Model], path: str | None, shipped: str) -> Model:
    """``load`` of the weights file at ``path``, or, for None, of the package's ``shipped``
    one (a path inside ``fusebot.perception``)."""
    if path is not None:
        return load(Path(path))
    with resources.as_file(resources.files("fusebot.perception") / shipped) as file:
        return load(file)


def read_weights(path: Path, kind: str, features: tuple[str, ...],
                 shapes: dict[str, tuple[int | str, ...]]) -> dict[str, np.ndarray]:
    """The arrays ``shapes`` names, as floats, from the weights file at ``path`` of a
    ``kind`` model (for messages) fitted on ``features``.

    ``shapes`` maps each array's name to its shape, a dimension given as ``"F"`` being the
    number of features and any other string a size shared by the arrays that name it.
    Every array must be finite; one called ``std`` (a standardization's spread) positive.

    Raises:
        InputError: not such a file (missing, a directory, not a NumPy archive, cut short),
            fitted on other features, an array missing, of another shape, not finite, or a
            spread that is not positive; one line naming ``path``.
    """
    try:  # NumPy leaves a file open when its archive is cut short: this open closes it
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as f:
            names = tuple(str(n) for n in f["features"])
            arrays = {k: np.asarray(f[k], float) for k in shapes}
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise InputError(f"weights: {path} is not {kind} ({reason})") from None
    if names != features:
        raise InputError(f"weights: {path} expects features {names}, not {features}")
    sizes: dict[str, int] = {"F": len(features)}
    for name, shape in shapes.items():
        if not _fits(arrays[name].shape, shape, sizes):
            want = tuple(sizes.get(d, d) if isinstance(d, str) else d for d in shape)
            raise InputError(f"weights: {path}: {name} has shape {arrays[name].shape}, "
                             f"expected {want}")
        if not np.all(np.isfinite(arrays[name])):
            raise InputError(f"weights: {path}: {name} is not finite everywhere")
    if "std" in arrays and not np.all(arrays["std"] > 0):
        raise InputError(f"weights: {path}: std must be positive (a feature of zero spread)")
    return arrays


def _fits(got: tuple[int, ...], shape: tuple[int | str, ...], sizes: dict[str, int]) -> bool:
    """Whether ``got`` is ``shape``, a named dimension taking the size ``sizes`` holds for
    it (its first sighting sets it)."""
    if len(got) != len(shape):
        return False
    for want, n in zip(shape, got, strict=True):
        if isinstance(want, str):
            want = sizes.setdefault(want, n)
        if want != n:
            return False
    return True
