"""A two-layer perceptron, the small learned models of perception share (the segmenter's
edge model, X-Ray's occupancy network): its forward pass, its weights file and its fit.

The weights are a NumPy ``.npz`` of plain arrays (never code, loaded with
``allow_pickle=False``) that names the features the model was fitted on; fitting is NumPy
too (Adam on the mean cross-entropy), so neither a model nor its training needs a
deep-learning library. CPU, no download.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar, TypeVar

import numpy as np
from scipy.special import expit

from fusebot.perception.weights_file import read_weights

P = TypeVar("P", bound="Perceptron")


@dataclass(frozen=True)
class Perceptron:
    """Standardized features -> ReLU hidden layer -> one logit. A model is a subclass that
    names its ``features`` and, for messages, its ``kind``.

    Attributes:
        mean, std: (F,) feature standardization.
        w1, b1: (F, K) and (K,) hidden layer (ReLU).
        w2, b2: (K,) and () output logit.
    """

    features: ClassVar[tuple[str, ...]] = ()
    kind: ClassVar[str] = "a perceptron"

    mean: np.ndarray
    std: np.ndarray
    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: float

    def logit(self, features: np.ndarray) -> np.ndarray:
        """(...,) logits of (..., F) features."""
        z = (features - self.mean) / self.std
        return np.maximum(z @ self.w1 + self.b1, 0.0) @ self.w2 + self.b2

    def probability(self, features: np.ndarray) -> np.ndarray:
        """(...,) the modelled probability of (..., F) features."""
        return expit(self.logit(features))

    def save(self, path: Path) -> None:
        """Write the weights as plain arrays, with the names of the features they expect."""
        np.savez(path, features=np.array(self.features), mean=self.mean, std=self.std,
                 w1=self.w1, b1=self.b1, w2=self.w2, b2=np.array(self.b2))

    @classmethod
    def load(cls: type[P], path: Path) -> P:
        """Read weights written by :meth:`save` for this model's features.

        Raises:
            ValueError: not such a file, fitted on other features, or weights of other
                shapes or not finite (:func:`~fusebot.perception.weights_file.read_weights`),
                one line naming ``path``.
        """
        a = read_weights(path, cls.kind, cls.features,
                         {"mean": ("F",), "std": ("F",), "w1": ("F", "K"), "b1": ("K",),
                          "w2": ("K",), "b2": ()})
        return cls(a["mean"], a["std"], a["w1"], a["b1"], a["w2"], float(a["b2"]))


def fit_perceptron(model: type[P], x: np.ndarray, y: np.ndarray, hidden: int, epochs: int,
                   seed: int = 0, batch: int = 4096, lr: float = 3e-3,
                   log=print) -> P:
    """A ``model`` (a :class:`Perceptron` subclass) of ``hidden`` units fitted by Adam on the
    mean cross-entropy of (N, F) features ``x`` against (N,) targets ``y`` in [0, 1] (a
    share is a soft label); ``log`` is given each epoch's line."""
    rng = np.random.default_rng(seed)
    mean, std = x.mean(axis=0), x.std(axis=0) + 1e-9
    z_all = (x - mean) / std
    params = [rng.normal(scale=1 / np.sqrt(x.shape[1]), size=(x.shape[1], hidden)),
              np.zeros(hidden), rng.normal(scale=1 / np.sqrt(hidden), size=hidden),
              np.zeros(())]
    m1 = [np.zeros_like(p) for p in params]
    m2 = [np.zeros_like(p) for p in params]
    t = 0
    for epoch in range(epochs):
        loss = 0.0
        order = rng.permutation(len(x))
        for start in range(0, len(x), batch):
            j = order[start : start + batch]
            z, target = z_all[j], y[j]
            w1, b1, w2, b2 = params
            hid = np.maximum(z @ w1 + b1, 0.0)
            logit = hid @ w2 + b2
            loss += float(np.sum(np.logaddexp(0.0, logit) - target * logit))
            g = (expit(logit) - target) / len(j)
            g_hid = np.outer(g, w2) * (hid > 0)
            grads = [z.T @ g_hid, g_hid.sum(axis=0), hid.T @ g, g.sum()]
            t += 1
            for k, grad in enumerate(grads):
                m1[k] = 0.9 * m1[k] + 0.1 * grad
                m2[k] = 0.999 * m2[k] + 0.001 * grad**2
                params[k] = params[k] - lr * (m1[k] / (1 - 0.9**t)) / (
                    np.sqrt(m2[k] / (1 - 0.999**t)) + 1e-8)
        log(f"epoch {epoch + 1}/{epochs}: cross-entropy {loss / len(x):.4f}")
    w1, b1, w2, b2 = params
    return model(mean, std, w1, b1, w2, float(b2))
