"""Painted identities: faces that no photo is built from, for identity variety in training.

The engine's photo identities (:data:`~.identity.PHOTOS`) are the only two openly licensed face
photos in the registry packages, so every photo subject is a variation of one of two people. A
painted identity ``painted<K>`` is a third kind: MediaPipe's canonical face, deformed by a smooth
per-identity field (face width and length, eye spacing and height, nose, brow ridge), with a texture
painted procedurally on a canvas in the head frame's x/y (seeded by ``K``):

* skin: one of a wide range of tones, low-frequency blotches, pores, a darker rim toward the face
  oval, warmer cheeks and nose;
* hair colour over the head rings (hair, ears, neck) and a random hairline on the forehead;
* brows along MediaPipe's brow landmarks: thickness, arch, gap, colour, softness;
* the eye region, where gaze models look: an upper-lid crease shadow, lash line / eyeliner
  thickness and darkness, a lower-lid line, socket shadow, optional eye shadow in a make-up colour;
* lips, nostrils, optional stubble.

The eyeballs themselves are rendered by :mod:`.eyes` as for every subject, and a
:class:`~.identity.Variation` still varies each subject of the identity (shape, skin tone, iris,
kappa, glasses). The faces are drawn, not photographed: they add variety the model must ignore, not
realism. Hand-written because no registry package paints faces onto a MediaPipe mesh.
"""

from __future__ import annotations

import re

import cv2
import numpy as np

from webeyetrack import constants
from webeyetrack.geometry import landmark_ids as ids
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.head_pose import weighted_procrustes

#: ``painted<K>``: K >= 0 seeds the identity.
PAINTED_PATTERN = re.compile(r"^painted(\d+)$")
#: Canvas size (px) and scale (px per cm of the head frame): the face is 15-17 cm, the head rings
#: reach 1.75 times the oval about its centre.
CANVAS_PX = 512
PX_PER_CM = 14.0

LIPS_OUTER = (61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291, 409, 270, 269, 267, 0, 37, 39, 40, 185)
LIPS_INNER = (78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308, 415, 310, 311, 312, 13, 82, 81, 80, 191)
NOSTRILS = (98, 327)
CHEEKS = (50, 280, 205, 425)
HAIR_COLOURS = np.array([(20, 16, 14), (45, 30, 20), (80, 55, 35), (120, 85, 50), (165, 120, 70), (200, 170, 120),
                         (110, 40, 20), (140, 135, 130), (200, 200, 195)], np.float64)
MAKEUP_COLOURS = np.array([(90, 60, 110), (60, 80, 120), (120, 80, 60), (60, 90, 70), (140, 90, 100)], np.float64)


def is_painted(name: str) -> bool:
    return PAINTED_PATTERN.match(name) is not None


def _smooth_noise(rng: np.random.Generator, size: int, sigma: float) -> np.ndarray:
    """Zero-mean, unit-std Gaussian noise blurred by ``sigma`` px."""
    n = cv2.GaussianBlur(rng.normal(0.0, 1.0, (size, size)).astype(np.float32), (0, 0), sigma)
    return (n - n.mean()) / (n.std() + 1e-6)


def _deform_identity(X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A smooth per-identity shape change (cm, head frame), on top of what Variation does."""
    X = X.copy()
    y_eye = float(X[[33, 263], 1].mean())
    # face width above / below the eyes, face length
    above = X[:, 1] < y_eye
    X[above, 0] *= rng.uniform(0.93, 1.07)
    X[~above, 0] *= rng.uniform(0.9, 1.1)
    X[:, 1] = y_eye + (X[:, 1] - y_eye) * np.where(above, rng.uniform(0.92, 1.08), rng.uniform(0.9, 1.12))
    # eye spacing and height: move the region around each eye together
    spacing, lift = rng.uniform(-0.35, 0.35), rng.uniform(-0.3, 0.3)
    for a, b in ((33, 133), (263, 362)):
        mid = (X[a] + X[b]) / 2.0
        d = np.linalg.norm(X[:, :2] - mid[:2], axis=1)
        w = np.clip(1.0 - (d - 1.8) / 1.6, 0.0, 1.0)
        X[:, 0] += np.sign(mid[0]) * spacing * w
        X[:, 1] += lift * w
    # brow ridge and cheekbones: depth bumps
    brow = np.exp(-((X[:, 1] - (y_eye - 1.6)) ** 2) / (2 * 0.8**2)) * (np.abs(X[:, 0]) < 6.5)
    X[:, 2] -= rng.uniform(-0.25, 0.35) * brow
    return X


def _poly(X: np.ndarray, idx, to_px) -> np.ndarray:
    return np.round(to_px(X[list(idx)]) * 16).astype(np.int32)


def painted_identity(name: str):
    """The :class:`~.identity.Identity` ``painted<K>`` (see module doc); deterministic in K."""
    from .identity import BROWS, EYE_LOWER, EYE_UPPER, FACE_OVAL, UPPER_RING1, UPPER_RING2, Identity

    m = PAINTED_PATTERN.match(name)
    if m is None:
        raise ValueError(f"not a painted identity name: {name!r} (expected painted<K>)")
    rng = np.random.default_rng([7919, int(m.group(1))])
    fm = FaceModel.load()
    X = _deform_identity(fm.vertices.astype(np.float64), rng)
    sel, w = fm.procrustes_ids, fm.procrustes_weights
    R0, _s, t0 = weighted_procrustes(fm.vertices[sel], X[sel], w)
    X = (X - t0) @ R0  # fitting the canonical face to it gives R = I, t = 0
    centre = X[list(FACE_OVAL), :2].mean(axis=0)
    offset = CANVAS_PX / 2.0 - PX_PER_CM * centre

    def to_px(P):
        return PX_PER_CM * np.asarray(P, np.float64)[..., :2] + offset

    size = CANVAS_PX
    shift = 4  # cv2 sub-pixel drawing: coordinates x16

    def draw_mask(fn, blur_px: float) -> np.ndarray:
        mk = np.zeros((size, size), np.float32)
        fn(mk)
        return cv2.GaussianBlur(mk, (0, 0), blur_px) if blur_px > 0 else mk

    def blend(img, mask, colour, strength=1.0):
        a = np.clip(mask * strength, 0.0, 1.0)[..., None]
        return img * (1.0 - a) + np.asarray(colour, np.float32) * a

    # --- skin and hair base ---
    tone = np.array([rng.uniform(70, 250), 0, 0])
    tone[1] = tone[0] * rng.uniform(0.66, 0.84)
    tone[2] = tone[1] * rng.uniform(0.72, 0.9)
    hair = HAIR_COLOURS[rng.integers(len(HAIR_COLOURS))] * rng.uniform(0.85, 1.15)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    img = np.empty((size, size, 3), np.float32)
    img[:] = hair
    oval = _poly(X, FACE_OVAL, to_px)
    face = draw_mask(lambda mk: cv2.fillPoly(mk, [oval], 1.0, cv2.LINE_AA, shift), 3.0)
    # below the face oval: neck and ears in skin, the rest hair
    chin_v = to_px(X[152])[1]
    neck = ((yy > chin_v - 10) & (np.abs(xx - size / 2) < PX_PER_CM * rng.uniform(4.5, 6.0))).astype(np.float32)
    ears = np.zeros((size, size), np.float32)
    for e in (234, 454):
        u, v = to_px(X[e])
        cv2.ellipse(ears, (int(u + np.sign(u - size / 2) * 10), int(v + 5)), (14, 30), 0, 0, 360, 1.0, -1)
    skin_area = np.clip(face + cv2.GaussianBlur(neck + ears * (rng.random() < 0.6), (0, 0), 4.0), 0, 1)
    skin = np.empty_like(img)
    skin[:] = tone
    blotch = _smooth_noise(rng, size, 18.0)
    pores = _smooth_noise(rng, size, 0.8)
    skin *= (1.0 + rng.uniform(0.03, 0.08) * blotch + rng.uniform(0.01, 0.04) * pores)[..., None]
    # darker toward the oval's rim, warmer cheeks and nose
    rim = 1.0 - cv2.GaussianBlur(face, (0, 0), 22.0)
    skin *= (1.0 - rng.uniform(0.08, 0.25) * np.clip(rim * face, 0, 1))[..., None]
    warm = draw_mask(lambda mk: [cv2.circle(mk, tuple(int(v) for v in to_px(X[c])), int(PX_PER_CM * 1.6), 1.0, -1)
                                 for c in (*CHEEKS, ids.NOSE_TIP)], 10.0)
    skin = blend(skin, warm, tone * np.array([1.05, 0.82, 0.8]), rng.uniform(0.1, 0.45))
    img = img * (1 - skin_area[..., None]) + skin * skin_area[..., None]
    # hairline: hair over the top of the forehead, an irregular edge
    top_v = to_px(X[10])[1]
    line = top_v + PX_PER_CM * rng.uniform(0.3, 3.0) + 10 * _smooth_noise(rng, size, 25.0)[0]
    fringe = (yy < line[None, :].repeat(size, 0)).astype(np.float32)
    fringe = cv2.GaussianBlur(fringe, (0, 0), 2.5)
    img = blend(img, fringe, hair)
    if rng.random() < 0.25:  # stubble
        jaw = draw_mask(lambda mk: cv2.fillPoly(mk, [oval], 1.0, cv2.LINE_AA, shift), 6.0) * (yy > to_px(X[2])[1])
        img *= (1.0 - jaw * rng.uniform(0.15, 0.35) * (0.6 + 0.4 * np.clip(pores, -1, 1)))[..., None]

    # --- eye region ---
    brow_col = hair * rng.uniform(0.5, 0.9)
    thick = PX_PER_CM * rng.uniform(0.22, 0.55)
    arch = PX_PER_CM * rng.uniform(-0.25, 0.35)
    brow_mask = np.zeros((size, size), np.float32)
    for side in ("right", "left"):
        pts = to_px(X[list(BROWS[side])])
        pts[:, 1] -= arch * np.sin(np.linspace(0.2, np.pi - 0.2, len(pts)))
        pts[:, 1] += PX_PER_CM * rng.uniform(-0.2, 0.3)
        p16 = np.round(pts * 16).astype(np.int32)
        cv2.polylines(brow_mask, [p16], False, 1.0, max(1, int(thick)), cv2.LINE_AA, shift)
    brow_mask = cv2.GaussianBlur(brow_mask, (0, 0), rng.uniform(0.8, 2.5))
    img = blend(img, brow_mask, brow_col, rng.uniform(0.55, 0.95))
    shadow_col = tone * rng.uniform(0.45, 0.7)
    liner_col = np.array([25, 18, 15]) * rng.uniform(0.6, 1.6)
    for side in ("right", "left"):
        up, lo = list(EYE_UPPER[side]), list(EYE_LOWER[side])
        socket = draw_mask(lambda mk, s=side: cv2.fillPoly(
            mk, [_poly(X, [EYE_UPPER[s][0], *UPPER_RING2[s], EYE_UPPER[s][-1], *reversed(EYE_LOWER[s])], to_px)],
            1.0, cv2.LINE_AA, shift), 5.0)
        img = blend(img, socket, shadow_col, rng.uniform(0.1, 0.35))
        if rng.random() < 0.3:  # eye shadow
            lid = draw_mask(lambda mk, s=side: cv2.fillPoly(
                mk, [_poly(X, [*EYE_UPPER[s], *reversed(UPPER_RING1[s])], to_px)], 1.0, cv2.LINE_AA, shift), 3.0)
            img = blend(img, lid, MAKEUP_COLOURS[rng.integers(len(MAKEUP_COLOURS))], rng.uniform(0.3, 0.7))
        crease = draw_mask(lambda mk, s=side: cv2.polylines(
            mk, [_poly(X, UPPER_RING1[s], to_px)], False, 1.0, 2, cv2.LINE_AA, shift), 1.2)
        img = blend(img, crease, shadow_col, rng.uniform(0.2, 0.6))
        lash_w = max(1, int(PX_PER_CM * rng.uniform(0.05, 0.16)))
        lashes = draw_mask(lambda mk, u=up, lw=lash_w: cv2.polylines(mk, [_poly(X, u, to_px)], False, 1.0, lw, cv2.LINE_AA, shift),
                           0.7)
        img = blend(img, lashes, liner_col, rng.uniform(0.6, 1.0))
        lower = draw_mask(lambda mk, d=lo: cv2.polylines(mk, [_poly(X, d, to_px)], False, 1.0, 1, cv2.LINE_AA, shift), 0.8)
        img = blend(img, lower, liner_col, rng.uniform(0.15, 0.5))

    # --- nose and mouth ---
    for n in NOSTRILS:
        u, v = to_px(X[n])
        nm = draw_mask(lambda mk, u=u, v=v: cv2.ellipse(mk, (int(u), int(v + 3)), (5, 3), 0, 0, 360, 1.0, -1), 1.5)
        img = blend(img, nm, tone * 0.35, 0.7)
    lip_col = tone * np.array([rng.uniform(0.85, 1.05), rng.uniform(0.5, 0.7), rng.uniform(0.5, 0.7)])
    lips = draw_mask(lambda mk: cv2.fillPoly(mk, [_poly(X, LIPS_OUTER, to_px)], 1.0, cv2.LINE_AA, shift), 1.2)
    img = blend(img, lips, lip_col, rng.uniform(0.4, 0.9))
    mouth = draw_mask(lambda mk: cv2.polylines(mk, [_poly(X, LIPS_INNER, to_px)], True, 1.0, 2, cv2.LINE_AA, shift), 0.8)
    img = blend(img, mouth, tone * 0.3, 0.8)
    photo = np.clip(img, 0, 255).astype(np.uint8)

    # landmarks on the canvas (478: the mesh, then each iris centre and its ring at 1.2 cm)
    lm = np.zeros((478, 3))
    lm[:468, :2] = to_px(X)
    lm[:468, 2] = PX_PER_CM * X[:, 2]
    r_px = PX_PER_CM * constants.IRIS_DIAMETER_CM / 2.0
    for c, ring, (a, b) in ((ids.RIGHT_IRIS_CENTER, ids.RIGHT_IRIS_RING, (33, 133)),
                            (ids.LEFT_IRIS_CENTER, ids.LEFT_IRIS_RING, (263, 362))):
        mid = (lm[a, :2] + lm[b, :2]) / 2.0
        lm[c, :2] = mid
        for k, (dx, dy) in zip(ring, ((1, 0), (0, -1), (-1, 0), (0, 1)), strict=True):
            lm[k, :2] = mid + r_px * np.array([dx, dy])
    A = np.array([[PX_PER_CM, 0.0, 0.0], [0.0, PX_PER_CM, 0.0]])
    return Identity(name, photo, lm, X, lm[:468, :2].copy(), (A, offset))
