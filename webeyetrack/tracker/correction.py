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

**Embedding readout** (card ``output_correction.embedding_ridge``, optional). The gain and offset
act on the answer only; what is left, the residual ``t - corrected`` of each calibration sample,
is then regressed on the sample's embedding by ridge regression (centred, in dual form since there
are fewer samples than embedding dimensions):

    readout(e) = mean_r + (e - mean_e) W,   W = Xc^T (Xc Xc^T + ridge * N * s I)^-1 (R - mean_r)

with Xc the centred calibration embeddings (N x D), R the residuals and
s = max(trace(Xc Xc^T) / (N D), floor), the mean variance of an embedding dimension, so the ridge
means the same for any number of frames per dot. The floor (card
``output_correction.embedding_variance_floor``, written at export from the validation subjects'
still-head windows, ``training/blazegaze/maml.py``'s ``embedding_variance_floor``) keeps the ridge
absolute when the calibration embeddings hardly move: a face that does not look at the dots (a still
photo, eyes that do not follow) varies only by frame noise, and a ridge relative to that noise would
read the noise as gaze. With the floor its readout shrinks toward zero instead. Unlike the gain it is fitted on frames: the residual is constant within a dot while the
embedding moves with noise, so the fit learns to ignore those directions. It is the person's
linear read-out of the encoder where the head's few steps cannot reach (a face unlike the
training faces). Only the embedding, not the head pose: the pose hardly varies during calibration,
and extrapolating it is the head's job.

**Head-movement penalty** (card ``output_correction.embedding_pose_subspace`` and
``embedding_pose_weight``, optional). A calibration sees the head in one place, so nothing in it
says how the readout should answer once the head has moved; but a head movement moves the embedding
too (the eye patch's appearance, the gaze angle to the same dot), and a readout fitted on still-head
frames turns that shift into an error of its own. The card carries the directions in which head
movements move the embedding and how much, measured on the training faces: the covariance
``P = U^T diag(v) U`` (rank m) of per-pose-cluster embedding offsets once each subject's gaze is
regressed out (``training/blazegaze/maml.py``'s ``embedding_pose_subspace``). The readout then
minimises, with mu = ``embedding_pose_weight``,

    |Xc W - R|^2 / N + ridge * s * |W|^2 + mu * tr(W^T P W)

where the last term is the mean squared change of the readout's answer that a typical head movement
would cause: mu = 1 weighs that change like the calibration's own misfit. In dual form, with
``A = ridge s I + mu P`` (inverted in closed form through U's orthonormal rows),

    W = A^-1 Xc^T (Xc A^-1 Xc^T + N I)^-1 (R - mean_r)

which is the plain readout above when mu = 0. The readout's ridge and this weight are chosen, like
the ridges above, on synthetic sessions
(``benchmarks/calibration_correction.py``). Hand-written for the same reason: a closed form of a
few lines, identical in both languages.

**Response map** (card ``output_correction.response_map``, optional). The head's mean answer is not
a straight line of the target: like any regressor trained on a bounded spread of targets it is
pulled toward where the training targets were dense, so toward the edges of the model screen its
answers fall short (measured on unseen subjects for the shipped model: a target at x = +0.39 of
the model screen is answered +0.33 on average, one 12 cm below the middle at +0.29 only +0.14;
``webeyetrack response-map``). A per-axis linear gain fitted on nine dots cannot undo a bend: on a
big monitor the edge dots sit where the answers are compressed, the fitted gain stretches to
reach them, and every dot in between is overshot. The card carries the model's measured mean
response as knots (``pred_k`` = mean answer to targets near ``target_k``, increasing) and every
answer ``p`` is first mapped through its inverse, piecewise linear per axis,

    h(p) = target_k + (p - pred_k) (target_k+1 - target_k) / (pred_k+1 - pred_k)   on [pred_k, pred_k+1]

and beyond the end knots ``h(p) = p + (target_end - pred_end)`` (slope 1: no extrapolated
stretch). Gain, offset and readout are then fitted and applied on ``h(p)``. Hand-written: a
monotone piecewise-linear lookup of a dozen knots, which both languages must compute identically.
The shipped card carries none: measured, the map helped one benchmark's sessions and not others
(docs/tracker/response_map.md).

**Readout fade** (card ``output_correction.embedding_readout_fade``, optional). The readout is fitted
where the head was during calibration, and nothing bounds what it answers once the head has moved:
there the embedding moves for reasons that are not gaze, and on some faces the readout then turns a
head movement into a correction of several cm (measured on the live protocol's sessions: one face
went from 3.3 cm with the gain and offset alone to 5.9 cm with the readout after a 5 cm / 9 deg
move). So the readout's answer is weighted by how near the frame's head is to where calibration saw it:

    weight = exp(-(|o - o_cal|^2 / s_cm^2 + |a - a_cal|^2 / s_deg^2) / 2)

with ``o`` the face origin (cm, camera frame) and ``a`` the head's (yaw, pitch, roll) in degrees
(:func:`webeyetrack.geometry.head_pose.euler_angles_deg`), ``o_cal`` and ``a_cal`` their means over
the calibration samples, ``s_cm`` and ``s_deg`` the card's ``translation_cm`` and ``rotation_deg``.
Near the calibration pose the readout is unchanged; far from it the correction is the gain and
offset alone. Hand-written for the same reason as the rest: one Gaussian weight.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EmbeddingReadout:
    """``readout(e) = offset + (e - mean) @ weights``: the residual after the gain and offset, read
    from the embedding (``weights`` is D x 2, row-major, flattened)."""

    mean: tuple[float, ...]
    weights: tuple[float, ...]
    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        if len(self.weights) != 2 * len(self.mean) or len(self.offset) != 2:
            raise ValueError(f"embedding readout: {len(self.mean)} means need {2 * len(self.mean)} weights, got {len(self.weights)}")

    @functools.cached_property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(mean, weights D x 2, offset) as arrays, made once: apply() runs every frame."""
        return np.asarray(self.mean), np.asarray(self.weights).reshape(-1, 2), np.asarray(self.offset)

    def apply(self, embedding) -> np.ndarray:
        e = np.asarray(embedding, dtype=np.float64)
        if e.shape[-1] != len(self.mean):
            raise ValueError(f"embedding readout: expected {len(self.mean)} embedding values, got {e.shape[-1]}")
        mean, w, offset = self._arrays
        return offset + (e - mean) @ w

    def to_dict(self) -> dict:
        return {"mean": list(self.mean), "weights": list(self.weights), "offset": list(self.offset)}

    @classmethod
    def from_dict(cls, d: dict | None) -> EmbeddingReadout | None:
        if not d:
            return None
        return cls(tuple(float(v) for v in d["mean"]), tuple(float(v) for v in d["weights"]), tuple(float(v) for v in d["offset"]))


#: A frame's head pose as the readout fade reads it: face origin x, y, z (cm, camera frame), then
#: yaw, pitch, roll (deg).
HEAD_POSE_DIM = 6


@dataclass(frozen=True)
class ReadoutFade:
    """The readout's weight falls with the head's distance from the calibration pose (module docs,
    "Readout fade"): ``anchor`` is the calibration samples' mean head pose (HEAD_POSE_DIM values)."""

    anchor: tuple[float, ...]
    translation_cm: float
    rotation_deg: float

    def __post_init__(self):
        if len(self.anchor) != HEAD_POSE_DIM or not all(np.isfinite(self.anchor)):
            raise ValueError(f"readout fade: the anchor needs {HEAD_POSE_DIM} finite numbers, got {self.anchor!r}")
        if not (self.translation_cm > 0 and self.rotation_deg > 0):
            raise ValueError(f"readout fade: translation_cm and rotation_deg must be > 0, got {self.translation_cm}, {self.rotation_deg}")

    def weight(self, head) -> np.ndarray:
        """Weight(s) in (0, 1] of head pose(s) ``head`` (..., HEAD_POSE_DIM)."""
        h = np.asarray(head, dtype=np.float64)
        if h.shape[-1] != HEAD_POSE_DIM:
            raise ValueError(f"readout fade: a head pose has {HEAD_POSE_DIM} values, got {h.shape[-1]}")
        d = h - np.asarray(self.anchor)
        q = (d[..., :3] ** 2).sum(axis=-1) / self.translation_cm ** 2 + (d[..., 3:] ** 2).sum(axis=-1) / self.rotation_deg ** 2
        return np.exp(-0.5 * q)

    def to_dict(self) -> dict:
        return {"anchor": list(self.anchor), "translation_cm": self.translation_cm, "rotation_deg": self.rotation_deg}

    @classmethod
    def from_dict(cls, d: dict | None) -> ReadoutFade | None:
        if not d:
            return None
        try:
            return cls(tuple(float(v) for v in d["anchor"]), float(d["translation_cm"]), float(d["rotation_deg"]))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"readout fade: needs anchor, translation_cm and rotation_deg, got {d!r}") from exc


@dataclass(frozen=True)
class PoseSubspace:
    """``P = U^T diag(variances) U``: how head movements move the embedding (module docs). ``basis``
    is U, m orthonormal rows of D values, row-major, flattened."""

    basis: tuple[float, ...]
    variances: tuple[float, ...]

    def __post_init__(self):
        m = len(self.variances)
        if m == 0 or len(self.basis) % m or not all(v >= 0 for v in self.variances):
            raise ValueError(f"pose subspace: {len(self.basis)} basis values do not make {m} rows, or a variance is negative")

    @property
    def dim(self) -> int:
        return len(self.basis) // len(self.variances)

    @functools.cached_property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(U as m x D, variances as m)"""
        return np.asarray(self.basis, dtype=np.float64).reshape(len(self.variances), -1), np.asarray(self.variances, dtype=np.float64)

    def to_dict(self) -> dict:
        u, v = self.arrays
        return {"basis": [[float(x) for x in row] for row in u], "variances": [float(x) for x in v]}

    @classmethod
    def from_dict(cls, d: dict) -> PoseSubspace:
        try:
            rows = [[float(x) for x in row] for row in d["basis"]]
            var = [float(x) for x in d["variances"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"pose subspace: needs 'basis' (m rows of D numbers) and 'variances' (m numbers): {exc}") from exc
        if len(rows) != len(var) or len({len(r) for r in rows}) != 1:
            raise ValueError(f"pose subspace: {len(rows)} basis rows (of lengths {sorted({len(r) for r in rows})}) for {len(var)} variances")
        u = np.asarray(rows)
        if not np.allclose(u @ u.T, np.eye(len(rows)), atol=1e-4):
            raise ValueError("pose subspace: the basis rows must be orthonormal")
        return cls(tuple(u.reshape(-1).tolist()), tuple(var))


@dataclass(frozen=True)
class ResponseMap:
    """Inverse of the head's mean response, per axis (module doc, "Response map")."""

    pred: tuple[tuple[float, ...], tuple[float, ...]]  # (x knots, y knots), strictly increasing
    target: tuple[tuple[float, ...], tuple[float, ...]]

    def __post_init__(self):
        for a in (0, 1):
            p, t = np.asarray(self.pred[a], float), np.asarray(self.target[a], float)
            if p.ndim != 1 or len(p) < 2 or p.shape != t.shape:
                raise ValueError("response map: each axis needs >= 2 knots, as many answers as targets")
            if not (np.isfinite(p).all() and np.isfinite(t).all()):
                raise ValueError("response map: knots must be finite")
            if (np.diff(p) <= 0).any() or (np.diff(t) <= 0).any():
                raise ValueError("response map: answers and targets must both increase strictly along the knots")

    def apply(self, p) -> np.ndarray:
        """h(p) of answers ``p`` (..., 2)."""
        p = np.asarray(p, dtype=np.float64)
        out = np.empty_like(p)
        for a in (0, 1):
            kp, kt = np.asarray(self.pred[a]), np.asarray(self.target[a])
            x = p[..., a]
            y = np.interp(x, kp, kt)
            y = np.where(x < kp[0], x + (kt[0] - kp[0]), y)
            out[..., a] = np.where(x > kp[-1], x + (kt[-1] - kp[-1]), y)
        return out

    def to_dict(self) -> dict:
        return {ax: {"pred": list(self.pred[a]), "target": list(self.target[a])} for a, ax in enumerate("xy")}

    @classmethod
    def from_dict(cls, d: dict | None) -> ResponseMap | None:
        if not d:
            return None
        try:
            return cls(tuple(tuple(float(v) for v in d[ax]["pred"]) for ax in "xy"),
                       tuple(tuple(float(v) for v in d[ax]["target"]) for ax in "xy"))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"response map: needs x and y, each with pred and target knots, got {d!r}") from exc


@dataclass(frozen=True)
class OutputCorrection:
    """Per-axis ``corrected = p + gain * (p - mean_p) + offset`` (x, y), plus the embedding readout
    when the card asks for one."""

    mean_p: tuple[float, float] = (0.0, 0.0)
    gain: tuple[float, float] = (0.0, 0.0)
    offset: tuple[float, float] = (0.0, 0.0)
    readout: EmbeddingReadout | None = None
    response: ResponseMap | None = None  # applied to the head's answer first
    fade: ReadoutFade | None = None  # the readout's weight by head pose

    def apply(self, p, embedding=None, head=None) -> np.ndarray:
        """Corrected answer(s) ``p`` (..., 2); with a readout also the frame's ``embedding`` (..., D);
        with a readout fade also its ``head`` pose (..., HEAD_POSE_DIM)."""
        p = np.asarray(p, dtype=np.float64)
        if self.response is not None:
            p = self.response.apply(p)
        out = p + np.asarray(self.gain) * (p - np.asarray(self.mean_p)) + np.asarray(self.offset)
        if self.readout is not None:
            if embedding is None:
                raise ValueError("this correction reads the embedding: pass the frame's embedding")
            r = self.readout.apply(embedding)
            if self.fade is not None:
                if head is None:
                    raise ValueError("this correction fades its readout with the head pose: pass the frame's head pose")
                r = r * self.fade.weight(head)[..., None]
            out = out + r
        return out

    def to_dict(self) -> dict:
        d = {k: list(getattr(self, k)) for k in ("mean_p", "gain", "offset")}
        if self.readout is not None:
            d["readout"] = self.readout.to_dict()
        if self.response is not None:
            d["response"] = self.response.to_dict()
        if self.fade is not None:
            d["fade"] = self.fade.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict | None) -> OutputCorrection | None:
        if not d:
            return None
        return cls(*(tuple(float(v) for v in d[k]) for k in ("mean_p", "gain", "offset")),
                   readout=EmbeddingReadout.from_dict(d.get("readout")), response=ResponseMap.from_dict(d.get("response")),
                   fade=ReadoutFade.from_dict(d.get("fade")))


def _card_number(oc: dict, key: str, default: float | None, positive: bool = False) -> float | None:
    """``output_correction[key]`` as a float >= 0 (> 0 with ``positive``); ``default`` when absent or null."""
    v = oc.get(key)
    if v is None:
        return default
    bound = "> 0" if positive else ">= 0"
    try:
        x = float(v)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"model card: output_correction.{key} must be a number {bound} (or absent), got {v!r}") from exc
    if not (x > 0 if positive else x >= 0):
        raise ValueError(f"model card: output_correction.{key} must be {bound} (or absent), got {v!r}")
    return x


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
    e = _card_number(oc, "embedding_ridge", None, positive=True)
    floor = _card_number(oc, "embedding_variance_floor", 0.0)
    opts = {"gain_ridge": g, "offset_ridge": o, "embedding_ridge": e, "embedding_variance_floor": floor}
    mu = _card_number(oc, "embedding_pose_weight", None)
    if mu is not None:
        if oc.get("embedding_pose_subspace") is None:
            raise ValueError("model card: output_correction.embedding_pose_weight needs embedding_pose_subspace")
        if e is None:
            raise ValueError("model card: output_correction.embedding_pose_weight needs embedding_ridge (it acts on the readout)")
        opts["embedding_pose_weight"] = mu
        opts["embedding_pose_subspace"] = PoseSubspace.from_dict(oc["embedding_pose_subspace"])
    if oc.get("response_map") is not None:
        opts["response_map"] = ResponseMap.from_dict(oc["response_map"])
    fade = oc.get("embedding_readout_fade")
    if fade is not None:
        if e is None:
            raise ValueError("model card: output_correction.embedding_readout_fade needs embedding_ridge (it acts on the readout)")
        if not isinstance(fade, dict):
            raise ValueError(f"model card: output_correction.embedding_readout_fade must be an object, got {fade!r}")
        opts["readout_fade"] = (_card_number(fade, "translation_cm", None, positive=True),
                                _card_number(fade, "rotation_deg", None, positive=True))
        if None in opts["readout_fade"]:
            raise ValueError(f"model card: output_correction.embedding_readout_fade needs translation_cm and rotation_deg, got {fade!r}")
    return opts


#: The readout is fitted on at most this many samples, evenly spaced in their order (the dual
#: form costs N^2 D + N^3 / 3: 360 samples are about 0.1-0.2 s in a browser). Nine dots give 90-180
#: frames; a long session with many drift-check points would give over a thousand.
READOUT_MAX_SAMPLES = 360


def readout_sample_indices(n: int, cap: int = READOUT_MAX_SAMPLES) -> np.ndarray:
    """Indices of the samples the readout is fitted on: all, or ``cap`` evenly spaced ones."""
    if n <= cap:
        return np.arange(n)
    return np.floor(np.arange(cap) * n / cap).astype(np.int64)


def fit_embedding_readout(embeddings, residuals, ridge: float, variance_floor: float = 0.0,
                          pose_subspace: PoseSubspace | None = None, pose_weight: float = 0.0) -> EmbeddingReadout:
    """Ridge regression of ``residuals`` (N, 2) on ``embeddings`` (N, D), see the module's docs;
    ``variance_floor``: the least per-dimension variance the ridge is relative to; ``pose_subspace``
    and ``pose_weight`` (mu): the head-movement penalty."""
    x = np.asarray(embeddings, dtype=np.float64)
    r = np.asarray(residuals, dtype=np.float64).reshape(-1, 2)
    if x.ndim != 2 or len(x) != len(r) or len(x) == 0:
        raise ValueError(f"fit_embedding_readout: need (N, D) embeddings and (N, 2) residuals, got {x.shape} and {r.shape}")
    if not ridge > 0:
        raise ValueError(f"fit_embedding_readout: ridge must be > 0, got {ridge}")
    if not variance_floor >= 0:
        raise ValueError(f"fit_embedding_readout: variance_floor must be >= 0, got {variance_floor}")
    if not pose_weight >= 0:
        raise ValueError(f"fit_embedding_readout: pose_weight must be >= 0, got {pose_weight}")
    if pose_weight > 0 and (pose_subspace is None or pose_subspace.dim != x.shape[1]):
        raise ValueError(f"fit_embedding_readout: pose_weight needs a pose subspace of {x.shape[1]} dimensions")
    keep = readout_sample_indices(len(x))
    x, r = x[keep], r[keep]
    n, d = x.shape
    mean = x.mean(axis=0)
    xc = x - mean
    mean_r = r.mean(axis=0)
    k = xc @ xc.T
    s = max(float(np.trace(k)) / (n * d), float(variance_floor))
    if s <= 1e-30:  # every embedding the same: nothing to read
        w = np.zeros((d, 2))
    elif pose_weight > 0:
        # A = ridge s I + mu U^T diag(v) U; A^-1 = (I - U^T diag(c) U) / (ridge s), c = mu v / (ridge s + mu v);
        # with Z = Xc U^T: Xc A^-1 Xc^T = (K - Z diag(c) Z^T) / (ridge s), A^-1 Xc^T = (Xc^T - U^T diag(c) Z^T) / (ridge s)
        u, v = pose_subspace.arrays
        lam = ridge * s
        c = pose_weight * v / (lam + pose_weight * v)
        z = xc @ u.T  # N x m
        alpha = np.linalg.solve((k - (z * c) @ z.T) / lam + n * np.eye(n), r - mean_r)  # Xc A^-1 Xc^T + N I
        w = (xc.T @ alpha - u.T @ (c[:, None] * (z.T @ alpha))) / lam
    else:
        alpha = np.linalg.solve(k + ridge * n * s * np.eye(n), r - mean_r)
        w = xc.T @ alpha
    return EmbeddingReadout(tuple(mean.tolist()), tuple(w.reshape(-1).tolist()), tuple(mean_r.tolist()))


def fit_output_correction(pred, target, gain_ridge: float, offset_ridge: float, embedding_ridge: float | None = None,
                          embeddings=None, embedding_variance_floor: float = 0.0,
                          embedding_pose_subspace: PoseSubspace | None = None, embedding_pose_weight: float = 0.0,
                          response_map: ResponseMap | None = None, readout_fade: tuple[float, float] | None = None,
                          head_poses=None) -> OutputCorrection:
    """Fit on calibration answers ``pred`` (N, 2) and their ``target`` (N, 2), same space; samples
    of one dot share the exact same target. With ``embedding_ridge`` also the embedding readout on
    the samples' ``embeddings`` (N, D), its ridge relative to at least ``embedding_variance_floor``.
    With ``response_map`` every answer goes through it first (the fit and the correction alike).
    With ``readout_fade`` = (translation_cm, rotation_deg) the readout fades with the head's distance
    from the samples' mean ``head_poses`` (N, HEAD_POSE_DIM)."""
    p = np.asarray(pred, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(target, dtype=np.float64).reshape(-1, 2)
    if len(p) == 0 or len(p) != len(t):
        raise ValueError(f"fit_output_correction: need matching non-empty (N, 2) arrays, got {p.shape} and {t.shape}")
    if response_map is not None:
        p = response_map.apply(p)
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
    c = OutputCorrection(tuple(mean_p.tolist()), tuple(gain.tolist()), tuple(offset.tolist()))
    if embedding_ridge is None:
        return OutputCorrection(c.mean_p, c.gain, c.offset, response=response_map)
    if embeddings is None:
        raise ValueError("fit_output_correction: embedding_ridge needs the samples' embeddings")
    readout = fit_embedding_readout(embeddings, t - c.apply(p), embedding_ridge, embedding_variance_floor,
                                    embedding_pose_subspace, embedding_pose_weight)
    fade = None
    if readout_fade is not None:
        h = None if head_poses is None else np.asarray(head_poses, dtype=np.float64)
        if h is None or h.shape != (n, HEAD_POSE_DIM):
            raise ValueError(f"fit_output_correction: readout_fade needs the samples' head poses ({n}, {HEAD_POSE_DIM}), "
                             f"got {None if h is None else h.shape}")
        fade = ReadoutFade(tuple(h.mean(axis=0).tolist()), float(readout_fade[0]), float(readout_fade[1]))
    return OutputCorrection(c.mean_p, c.gain, c.offset, readout, response_map, fade)
