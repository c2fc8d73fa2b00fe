"""The two baselines BlazeGaze is compared with, on the same frames and calibration samples.

* :class:`WebGazerRidge`: WebGazer's regression. Each eye (the two halves of the normalised eye
  patch: the subject's right eye is the left half) is turned to grayscale, resized to 10 x 6
  (width x height), histogram-equalised; the two 60-pixel vectors are concatenated (120 features)
  and a ridge regression (lambda 1e-5, as in WebGazer) maps them to the normalised PoG. It is a
  per-user model: with no calibration sample it can only answer the screen centre.
* :class:`GeometryRidge`: ridge on landmark geometry, ``eye_features`` (iris offsets in the eye
  frame, lid apertures) plus the 12 head-pose numbers BlazeGaze sees. Features are standardised
  with statistics of the training subjects. With k = 0 it uses a population fit on the training
  subjects; with k >= 1, a per-user fit on the k calibration samples.
"""

from __future__ import annotations

import cv2
import numpy as np

WEBGAZER_EYE_SIZE = (10, 6)  # (width, height), as in WebGazer


def webgazer_features(patches: np.ndarray) -> np.ndarray:
    """(N, 120) float features from uint8 eye patches (N, 128, 512, 3)."""
    p = np.asarray(patches)
    if p.ndim != 4 or p.shape[-1] != 3 or p.dtype != np.uint8:
        raise ValueError(f"webgazer_features: need uint8 (N,H,W,3), got {p.dtype} {p.shape}")
    half = p.shape[2] // 2
    out = np.empty((len(p), 2 * WEBGAZER_EYE_SIZE[0] * WEBGAZER_EYE_SIZE[1]), dtype=np.float32)
    for i, img in enumerate(p):
        parts = []
        for eye in (img[:, :half], img[:, half:]):
            g = cv2.cvtColor(np.ascontiguousarray(eye), cv2.COLOR_RGB2GRAY)
            g = cv2.resize(g, WEBGAZER_EYE_SIZE, interpolation=cv2.INTER_AREA)
            parts.append(cv2.equalizeHist(g).reshape(-1))
        out[i] = np.concatenate(parts)
    return out


def ridge_fit(X: np.ndarray, Y: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Ridge with an unpenalised intercept: returns (W (F, 2), b (2,)) minimising
    ||X W + b - Y||^2 + lam ||W||^2. Solved in the dual when N < F (min-norm for tiny N)."""
    X = np.asarray(X, dtype=np.float64)
    Y = np.asarray(Y, dtype=np.float64)
    if len(X) == 0:
        raise ValueError("ridge_fit: no samples")
    mx, my = X.mean(0), Y.mean(0)
    Xc, Yc = X - mx, Y - my
    n, f = Xc.shape
    if n < f:
        W = Xc.T @ np.linalg.solve(Xc @ Xc.T + lam * np.eye(n), Yc)
    else:
        W = np.linalg.solve(Xc.T @ Xc + lam * np.eye(f), Xc.T @ Yc)
    return W, my - mx @ W


class WebGazerRidge:
    """Per-user ridge on 10x6 histogram-equalised eye images."""

    def __init__(self, lam: float = 1e-5):
        self.lam = lam
        self.W: np.ndarray | None = None
        self.b = np.zeros(2)

    def fit(self, feats: np.ndarray, targets: np.ndarray) -> WebGazerRidge:
        if len(feats) == 0:
            self.W, self.b = None, np.zeros(2)
        else:
            # raw 0..255 equalised pixel values, as WebGazer regresses them
            self.W, self.b = ridge_fit(feats, targets, self.lam)
        return self

    def predict(self, feats: np.ndarray) -> np.ndarray:
        if self.W is None:
            return np.zeros((len(feats), 2), dtype=np.float32)
        return (feats @ self.W + self.b).astype(np.float32)


class GeometryRidge:
    """Ridge on [eye_features, head pose], standardised with population statistics."""

    def __init__(self, lam: float, mean: np.ndarray, std: np.ndarray):
        self.lam = lam
        self.mean = mean
        self.std = np.where(std > 1e-8, std, 1.0)
        self.W: np.ndarray | None = None
        self.b = np.zeros(2)

    @classmethod
    def population(cls, feats: np.ndarray, targets: np.ndarray, lam: float) -> GeometryRidge:
        model = cls(lam, feats.mean(0), feats.std(0))
        return model.fit(feats, targets)

    def fit(self, feats: np.ndarray, targets: np.ndarray) -> GeometryRidge:
        self.W, self.b = ridge_fit((feats - self.mean) / self.std, targets, self.lam)
        return self

    def predict(self, feats: np.ndarray) -> np.ndarray:
        if self.W is None:
            return np.zeros((len(feats), 2), dtype=np.float32)
        return (((feats - self.mean) / self.std) @ self.W + self.b).astype(np.float32)
