"""Output correction: the last step of personalisation. Twin of ``web/src/tracker/correction.js``.

After the gaze head's SGD steps (the meta-learned part, which can only nudge the head), a per-axis
linear map is fitted from the adapted head's answers on the calibration samples to their targets,
in the model's output space (normalised on the card's ``output_screen``):

    corrected = p + gain * (p - mean_p) + offset          (per axis x, y)

    offset = sum_j n_j (t_j - p_j) / (N * (1 + offset_ridge))
    gain   = sum_j n_j (t_j - p_j) (p_j - mean_p) / (sum_j n_j (p_j - mean_p)^2 + gain_ridge * N)

over the calibration dots j (samples grouped by target; p_j their mean answer, n_j their count,
N = sum n_j, mean_p = sum n_j p_j / N): ridge regression of the residual on the centred answer,
shrunk toward "no change" (the two terms are orthogonal, so they are fitted separately). The gain
is fitted on dot means, not frames: within one dot the answers vary only by noise, and a fit on
frames would take that noise for a gain (one dot would collapse every answer onto its target).
It removes what a few gradient steps on the head cannot: a person's constant offset (several cm
are common: kappa, eye shape, a face unlike the training faces) and a compressed or stretched
range. The card's ``adaptation.output_correction`` gives the two ridges (absent: no correction);
the values shipped were chosen on synthetic sessions of faces outside every training set
(``benchmarks/calibration_correction.py``).
Hand-written because it is four closed-form numbers, not a model fit a library would add to.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class OutputCorrection:
    """Per-axis ``corrected = p + gain * (p - mean_p) + offset`` (x, y)."""

    mean_p: tuple[float, float] = (0.0, 0.0)
    gain: tuple[float, float] = (0.0, 0.0)
    offset: tuple[float, float] = (0.0, 0.0)

    def apply(self, p) -> np.ndarray:
        p = np.asarray(p, dtype=np.float64)
        return p + np.asarray(self.gain) * (p - np.asarray(self.mean_p)) + np.asarray(self.offset)

    def to_dict(self) -> dict:
        return {k: list(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict | None) -> OutputCorrection | None:
        if not d:
            return None
        return cls(*(tuple(float(v) for v in d[k]) for k in ("mean_p", "gain", "offset")))


def card_correction_options(card: dict) -> dict | None:
    """``adaptation.output_correction`` of a model card, checked (None when the card has none)."""
    oc = (card.get("adaptation") or {}).get("output_correction")
    if oc is None:
        return None
    try:
        g, o = float(oc["gain_ridge"]), float(oc["offset_ridge"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"model card: adaptation.output_correction needs numeric gain_ridge and offset_ridge, got {oc!r}") from exc
    if not (g >= 0 and o >= 0):
        raise ValueError(f"model card: output_correction ridges must be >= 0, got {oc!r}")
    return {"gain_ridge": g, "offset_ridge": o}


def fit_output_correction(pred, target, gain_ridge: float, offset_ridge: float) -> OutputCorrection:
    """Fit on calibration answers ``pred`` (N, 2) and their ``target`` (N, 2), same space; samples
    of one dot share the exact same target."""
    p = np.asarray(pred, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(target, dtype=np.float64).reshape(-1, 2)
    if len(p) == 0 or len(p) != len(t):
        raise ValueError(f"fit_output_correction: need matching non-empty (N, 2) arrays, got {p.shape} and {t.shape}")
    n = len(p)
    # dots: samples with the same target (exact equality: they come from one calibration point)
    _, group, counts = np.unique(t, axis=0, return_inverse=True, return_counts=True)
    group = group.reshape(-1)
    w = counts.astype(np.float64)[:, None]
    pj = np.zeros((len(counts), 2))
    tj = np.zeros((len(counts), 2))
    np.add.at(pj, group, p)
    np.add.at(tj, group, t)
    pj, tj = pj / w, tj / w
    mean_p = p.mean(axis=0)
    r = tj - pj
    d = pj - mean_p
    offset = (w * r).sum(axis=0) / (n * (1.0 + offset_ridge))
    den = (w * d * d).sum(axis=0) + gain_ridge * n
    gain = np.where(den > 1e-15, (w * r * d).sum(axis=0) / np.where(den > 1e-15, den, 1.0), 0.0)
    return OutputCorrection(tuple(mean_p.tolist()), tuple(gain.tolist()), tuple(offset.tolist()))
