"""Random spectacle frames drawn onto eye patches during stage-1 training (issue #13).

Why: on the session benchmark, the new faces that wear the synthetic engine's glasses hold most of
the error after the head moves (docs/training/painted480v/README.md), and rendering one face with
and without them, or without their temple arms, showed that the frames themselves cost it
(``benchmarks/glasses_variants.py``). Training on painted subjects with glasses made those faces
worse, not better: a model that sees a person's frames in every frame can use them (they move with
the head). Frames drawn afresh on every training patch, at a random place, size, shape, thickness
and colour, carry no gaze and no head pose, so the cheapest way to the loss is to look through
them. The reconstruction target stays the patch without them (a denoising target), which asks the
embedding for the same.

What is drawn, in patch units (the patch is two eye distances wide, the eyes near x = W/4 and 3W/4;
``webeyetrack.geometry.eye_patch``): two rims (superellipses from an ellipse to a rounded
rectangle, mirrored about the patch centre with their own jitter), the bridge between their inner
ends, and on each side with probability 1/2 a temple arm from the rim's outer end, plus a faint
lens tint inside the rims. Widths are coverage (a one-pixel soft edge), so thin rims are drawn as
thin as they are. Hand-written: no TensorFlow image op draws anti-aliased curves.
"""

from __future__ import annotations

#: Ranges, as fractions of the patch width W (rims' half-width and thickness, arm length) or of
#: its height H (rims' half-height, vertical offsets). Real frames: lenses 4.5-5.5 cm wide and
#: 2.8-4.5 cm high, rims 0.03-0.25 cm thick, against an eye distance of about 6.3 cm (W = 12.6 cm);
#: the synthetic engine's since renderer version 4 are 4.2-5.6 by 2.9-4.2 cm (``synth/identity.py``;
#: before, 2.2-2.8 by 1.5-2.2). The ranges below cover both and more.
RIM_HALF_WIDTH_W = (0.09, 0.24)
RIM_HALF_HEIGHT_H = (0.3, 0.9)
RIM_EXPONENT = (2.0, 6.0)  # 2: ellipse; larger: closer to a rectangle
RIM_CENTRE_JITTER_W = 0.04  # horizontal, each rim on its own
RIM_CENTRE_DY_H = (-0.1, 0.25)  # vertical offset of both rims from the eyes' line (+ down)
THICKNESS_W = (0.002, 0.02)
ARM_LENGTH_W = (0.02, 0.15)
ARM_ANGLE_RAD = 0.5  # arms leave the rim within +-0.5 rad of the horizontal
OPACITY = (0.5, 1.0)
TINT = (0.0, 0.08)


def _segment_distance(tf, u, v, ax, ay, bx, by):
    """Distance (B, H, W) of the pixel grid (u, v) to the segments a-b (each (B, 1, 1))."""
    dx, dy = bx - ax, by - ay
    t = tf.clip_by_value(((u - ax) * dx + (v - ay) * dy) / (dx * dx + dy * dy + 1e-6), 0.0, 1.0)
    return tf.sqrt(tf.square(u - ax - t * dx) + tf.square(v - ay - t * dy))


def _rim(tf, u, v, cx, cy, a, b, p):
    """(distance to the superellipse |du/a|^p + |dv/b|^p = 1, inside mask), each (B, H, W).

    The distance is the first-order one, |r - 1| / |grad r| with r the superellipse's radius:
    exact on a circle and close on the thin band a rim covers."""
    du, dv = (u - cx) / a, (v - cy) / b
    au, av = tf.abs(du) + 1e-6, tf.abs(dv) + 1e-6
    s = tf.pow(au, p) + tf.pow(av, p)
    r = tf.pow(s, 1.0 / p)
    # dr/du = r^(1-p) |du|^(p-1) / a (in sign), likewise for v
    k = tf.pow(r, 1.0 - p)
    gu, gv = k * tf.pow(au, p - 1.0) / a, k * tf.pow(av, p - 1.0) / b
    return tf.abs(r - 1.0) / (tf.sqrt(gu * gu + gv * gv) + 1e-6), tf.cast(r < 1.0, u.dtype)


def draw_frames(tf, x, prob: float):
    """``x`` (B, H, W, 3) in 0..1 with spectacle frames on each patch with probability ``prob``."""
    shape = tf.shape(x)
    B, H, W = shape[0], shape[1], shape[2]
    Hf, Wf = tf.cast(H, tf.float32), tf.cast(W, tf.float32)

    def uni(lo, hi, n=1):
        return tf.random.uniform([B, 1, 1] if n == 1 else [B, 1, 1, n], lo, hi)

    u = tf.range(Wf)[None, None, :] + tf.zeros([B, H, W])
    v = tf.range(Hf)[None, :, None] + tf.zeros([B, H, W])
    a = uni(*RIM_HALF_WIDTH_W) * Wf
    b = uni(*RIM_HALF_HEIGHT_H) * Hf
    p = uni(*RIM_EXPONENT)
    cy = (0.5 + uni(*RIM_CENTRE_DY_H)) * Hf
    half_t = 0.5 * uni(*THICKNESS_W) * Wf
    dist, inside = [], []
    ends = []
    for eye_x, outward in ((0.25, -1.0), (0.75, 1.0)):  # the rim on the patch's left, then right
        cx = (eye_x + uni(-RIM_CENTRE_JITTER_W, RIM_CENTRE_JITTER_W)) * Wf
        d, m = _rim(tf, u, v, cx, cy, a, b, p)
        dist.append(d)
        inside.append(m)
        ends.append((cx, outward))
    # bridge: inner ends of the rims, a little above the rims' centre line, through a raised middle
    (lcx, _), (rcx, _) = ends
    by = cy - uni(0.0, 0.4) * b
    mx, my = 0.5 * (lcx + a + rcx - a), by - uni(0.0, 0.3) * b
    dist.append(_segment_distance(tf, u, v, lcx + a, by, mx, my))
    dist.append(_segment_distance(tf, u, v, mx, my, rcx - a, by))
    # temple arms from the outer ends, each there with probability 1/2 (far from the patch when not)
    for cx, outward in ends:
        ang = uni(-ARM_ANGLE_RAD, ARM_ANGLE_RAD)
        length = uni(*ARM_LENGTH_W) * Wf
        sx, sy = cx + outward * a, cy - uni(0.0, 0.5) * b
        ex, ey = sx + outward * length * tf.cos(ang), sy + length * tf.sin(ang)
        present = tf.cast(uni(0.0, 1.0) < 0.5, tf.float32)
        dist.append(_segment_distance(tf, u, v, sx, sy, ex, ey) + (1.0 - present) * 1e6)
    d = tf.reduce_min(tf.stack(dist, axis=0), axis=0)
    cover = tf.clip_by_value(half_t - d + 0.5, 0.0, 1.0) * tf.minimum(1.0, 2.0 * half_t)
    on = tf.cast(uni(0.0, 1.0) < prob, tf.float32)
    alpha = (cover * uni(*OPACITY) * on)[..., None]
    # colour: dark plastic most of the time, otherwise any (metal, clear, coloured)
    dark = tf.cast(uni(0.0, 1.0, 3)[..., :1] < 0.6, tf.float32)
    colour = dark * uni(0.0, 0.25, 3) + (1.0 - dark) * uni(0.0, 1.0, 3)
    tint = (tf.maximum(inside[0], inside[1]) * uni(*TINT) * on)[..., None]
    x = x * (1.0 - tint) + 0.95 * tint
    return x * (1.0 - alpha) + colour * alpha


def contact_sheet(data_dirs, out_png, n: int = 12, seed: int = 0) -> None:
    """Draw ``n`` training patches of ``data_dirs`` (left) beside the same with frames (right)."""
    from pathlib import Path

    import cv2
    import numpy as np

    from . import keras_modules
    from .data import ShardDataset

    tf, _ = keras_modules()
    ds = ShardDataset(data_dirs)
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(len(ds.frames), size=n, replace=False))
    x = ds.patches(idx).astype(np.float32) / 255.0
    tf.random.set_seed(seed)
    y = draw_frames(tf, tf.constant(x), 1.0).numpy()
    rows = [np.concatenate([x[i], np.ones((x.shape[1], 8, 3), np.float32), y[i]], axis=1) for i in range(n)]
    sheet = np.concatenate([np.concatenate([r, np.ones((4, r.shape[1], 3), np.float32)]) for r in rows])
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out_png), cv2.cvtColor(np.round(sheet * 255).astype(np.uint8), cv2.COLOR_RGB2BGR))


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="Contact sheet: training patches without and with random frames.")
    ap.add_argument("data", nargs="+", help="synthetic dataset folders")
    ap.add_argument("--out", required=True, help="PNG to write")
    ap.add_argument("--n", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    contact_sheet(a.data, a.out, a.n, a.seed)
