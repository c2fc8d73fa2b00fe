"""Stage-1 and stage-2 losses (paper, "Gaze-Aware Representation Learning") and sample weights.

All gaze quantities are normalised PoG in [-0.5, 0.5]^2.
"""

from __future__ import annotations

import numpy as np

from . import keras_modules


def grid_weights(targets: np.ndarray, grid: int = 30, clip: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-frequency sample weights from a ``grid`` x ``grid`` histogram of normalised targets.

    Returns ``(weights (N,), table (grid, grid))``; weights average 1 over ``targets`` before
    clipping at ``clip`` (a cell with a single sample would otherwise dominate). ``table[iy, ix]``
    is the weight of a target in cell (ix, iy) and is what :func:`lookup_weights` uses for new data.
    """
    t = np.asarray(targets, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] != 2 or len(t) == 0:
        raise ValueError(f"grid_weights: need targets (N, 2), got {t.shape}")
    ix, iy = _cells(t, grid)
    counts = np.zeros((grid, grid))
    np.add.at(counts, (iy, ix), 1)
    occupied = int((counts > 0).sum())
    table = np.where(counts > 0, len(t) / (occupied * np.maximum(counts, 1)), 1.0)
    table = np.minimum(table, clip)
    return table[iy, ix].astype(np.float32), table.astype(np.float32)


def lookup_weights(table: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Weights of ``targets`` (N, 2) from a table made by :func:`grid_weights`."""
    ix, iy = _cells(np.asarray(targets, dtype=np.float64), table.shape[0])
    return table[iy, ix].astype(np.float32)


def _cells(t: np.ndarray, grid: int) -> tuple[np.ndarray, np.ndarray]:
    u = np.clip(t + 0.5, 0.0, 1.0 - 1e-9)
    return (u[:, 0] * grid).astype(int), (u[:, 1] * grid).astype(int)


def weighted_gaze_loss(g_true, g_pred, w):
    """(1/B) sum_i w_i ||g_pred_i - g_true_i||^2 (TensorFlow tensors)."""
    tf, _ = keras_modules()
    return tf.reduce_mean(w * tf.reduce_sum(tf.square(g_pred - g_true), axis=-1))


def reconstruction_loss(image, recon):
    """Pixel-wise MSE between the input patch (0..1) and its reconstruction."""
    tf, _ = keras_modules()
    return tf.reduce_mean(tf.square(image - recon))


def embedding_consistency_loss(z, g, w, eps: float = 1e-6):
    """(1/B^2) sum_ij w_ij (||z_i - z_j|| - delta_ij)^2 with delta_ij the PoG distance / its max.

    ``w_ij`` = (w_i + w_j) / 2. The embedding distance uses sqrt(d^2 + 1e-12) so that the diagonal
    (i = j) has a finite gradient.
    """
    tf, _ = keras_modules()
    dz = tf.sqrt(tf.reduce_sum(tf.square(z[:, None, :] - z[None, :, :]), axis=-1) + 1e-12)
    dg = tf.sqrt(tf.reduce_sum(tf.square(g[:, None, :] - g[None, :, :]), axis=-1) + 1e-12)
    delta = dg / (tf.reduce_max(dg) + eps)
    wij = 0.5 * (w[:, None] + w[None, :])
    return tf.reduce_mean(wij * tf.square(dz - delta))


def adaptation_loss_np(pred: np.ndarray, target: np.ndarray) -> float:
    """The on-device adaptation loss: mean over samples of the squared PoG error (unit weights)."""
    return float(np.mean(np.sum((pred - target) ** 2, axis=1)))


def calibrated_task_loss(pog, g, tasks: int, support: int, gain_ridge: float, offset_ridge: float,
                         emb=None, embedding_ridge: float | None = None):
    """Mean squared query error after the deployed output correction fitted on each task's support.

    ``pog`` and ``g`` (tasks * (support + query), 2) hold ``tasks`` consecutive tasks, each its
    ``support`` frames first. Per task and axis, the correction of
    ``webeyetrack/tracker/correction.py`` (``fit_output_correction`` with one sample per dot) is
    fitted in closed form on the support answers p and targets t: offset = mean(t - p) /
    (1 + offset_ridge), gain = sum((t - p)(p - mean_p)) / (sum((p - mean_p)^2) + gain_ridge * support);
    each query answer q becomes q + gain (q - mean_p) + offset. With ``embedding_ridge`` and the
    frames' embeddings ``emb`` (same rows, D values) the embedding readout follows, as
    ``fit_embedding_readout`` fits it (dual form, ridge relative to the support's mean variance per
    dimension, no floor): the support residuals regressed on the support embeddings, added to each
    query answer. Gradients flow through the fits, so the loss charges the network only for what one
    calibration cannot take away (TensorFlow).
    """
    tf, _ = keras_modules()
    p = tf.reshape(pog, [tasks, -1, 2])
    t = tf.reshape(g, [tasks, -1, 2])
    ps, ts, pq, tq = p[:, :support], t[:, :support], p[:, support:], t[:, support:]
    mean_p = tf.reduce_mean(ps, axis=1, keepdims=True)
    d = ps - mean_p
    r = ts - ps
    offset = tf.reduce_mean(r, axis=1, keepdims=True) / (1.0 + offset_ridge)
    gain = tf.reduce_sum(r * d, axis=1, keepdims=True) / (
        tf.reduce_sum(d * d, axis=1, keepdims=True) + gain_ridge * support)
    corrected = pq + gain * (pq - mean_p) + offset
    if embedding_ridge is not None:
        e = tf.reshape(emb, [tasks, tf.shape(p)[1], -1])
        es, eq = e[:, :support], e[:, support:]
        mean_e = tf.reduce_mean(es, axis=1, keepdims=True)
        xc = es - mean_e
        k = tf.matmul(xc, xc, transpose_b=True)  # (tasks, support, support)
        dim = tf.cast(tf.shape(e)[2], k.dtype)
        scale = tf.linalg.trace(k) / (support * dim)  # mean variance per dimension
        res = ts - (ps + gain * d + offset)
        mean_r = tf.reduce_mean(res, axis=1, keepdims=True)
        eye = tf.eye(support, dtype=k.dtype)[None]
        alpha = tf.linalg.solve(k + embedding_ridge * support * scale[:, None, None] * eye, res - mean_r)
        corrected = corrected + mean_r + tf.matmul(tf.matmul(eq - mean_e, xc, transpose_b=True), alpha)
    return tf.reduce_mean(tf.reduce_sum(tf.square(corrected - tq), axis=-1))
