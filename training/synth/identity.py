"""Face identities lifted from photos, and subjects = identity x procedural variation.

An :class:`Identity` is built once per photo:

1. MediaPipe (:class:`webeyetrack.landmarks.FaceLandmarker`) finds the 478 landmarks ``(u, v, z)``
   in the photo (px; ``z`` in the same pixel scale, see :mod:`webeyetrack`).
2. A weighted Procrustes (similarity) of MediaPipe's canonical face (head frame, cm) onto those
   landmarks, on :attr:`FaceModel.procrustes_ids` / ``procrustes_weights``, undoes the photo's head
   pose and scale; the lifted mesh keeps the person's x/y shape, and its depth is blended with the
   canonical depth (MediaPipe's single-image ``z`` is noisy).
3. It is scaled metrically so that its iris diameter (mean of the two iris rings) is
   ``iris_diameter_cm`` (1.2 cm default), and re-aligned by weighted Procrustes so that fitting the
   canonical face to it gives ``R = I, t = 0``: the rendered head pose labels then live in the same
   head frame as the estimator's (:func:`webeyetrack.geometry.head_pose.reconstruct_face`).
4. Its texture is the photo itself: every mesh vertex keeps its photo pixel, so a re-posed triangle
   is an affine warp of the photo triangle.

Rings of extra vertices outside MediaPipe's face oval, pushed back in depth, carry the photo's
hair, ears and neck along with the head, so the face is not a floating mask; the outermost ring
fades to transparent over the background.

A :class:`Subject` is an identity with a :class:`Variation` (seeded): face-shape deformation, skin
tone, brows, eye width and openness, iris colour and texture, pupil size, kappa, glasses.
Variation 0 of an identity is the unmodified photo (with default eyes).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from webeyetrack import constants
from webeyetrack.geometry import landmark_ids as ids
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.head_pose import weighted_procrustes

# --- landmark groups used by the renderer (MediaPipe 468-vertex topology; subject's right/left) ---
#: Eyelid contours from the outer to the inner corner (9 points each; ends are the corners).
EYE_UPPER = {"right": (33, 246, 161, 160, 159, 158, 157, 173, 133), "left": (263, 466, 388, 387, 386, 385, 384, 398, 362)}
EYE_LOWER = {"right": (33, 7, 163, 144, 145, 153, 154, 155, 133), "left": (263, 249, 390, 373, 374, 380, 381, 382, 362)}
#: Rings of skin above the upper lid (7 points each, matching EYE_UPPER[1:-1]).
UPPER_RING1 = {"right": (247, 30, 29, 27, 28, 56, 190), "left": (467, 260, 259, 257, 258, 286, 414)}
UPPER_RING2 = {"right": (113, 225, 224, 223, 222, 221, 189), "left": (342, 445, 444, 443, 442, 441, 413)}
#: Skin ring below the lower lid (7 points, matching EYE_LOWER[1:-1]).
LOWER_RING1 = {"right": (25, 110, 24, 23, 22, 26, 112), "left": (255, 339, 254, 253, 252, 256, 341)}
EYE_CORNERS = {"right": (ids.RIGHT_EYE_OUTER, ids.RIGHT_EYE_INNER), "left": (ids.LEFT_EYE_OUTER, ids.LEFT_EYE_INNER)}
BROWS = {"right": (70, 63, 105, 66, 107), "left": (300, 293, 334, 296, 336)}
#: MediaPipe's face oval (the canonical mesh's only boundary loop), in loop order.
FACE_OVAL = (10, 338, 297, 332, 284, 251, 389, 356, 454, 323, 361, 288, 397, 365, 379, 378, 400, 377,
             152, 148, 176, 149, 150, 136, 172, 58, 132, 93, 234, 127, 162, 21, 54, 103, 67, 109)
IRIS_RINGS = {"right": ids.RIGHT_IRIS_RING, "left": ids.LEFT_IRIS_RING}

#: Head rings outside the face oval: (scale of the oval about its centre in x/y, extra depth into
#: the head in cm, opacity). They carry hair, ears, neck and some photo background.
HEAD_RINGS = ((1.15, 1.2, 1.0), (1.36, 3.2, 1.0), (1.52, 4.8, 0.6), (1.75, 6.5, 0.0))

#: Triangle kinds.
KIND_FACE, KIND_EYE_RIGHT, KIND_EYE_LEFT, KIND_HEAD = 0, 1, 2, 3

#: Eyeball radius, cm (adult human eye: 24 mm axial length).
EYEBALL_RADIUS_CM = 1.2

# Person-specific eye parameters that no camera image shows, so only calibration can correct them.
# Population spreads from the eye-tracking and ophthalmic literature: the angle between visual and
# optical axis (kappa) is about 5 deg horizontally (optical axis temporal) and 1-2 deg vertically,
# with an inter-subject spread of about 1.5 deg on each axis and up to about 1 deg between a
# person's two eyes (Guestrin & Eizenman 2006, IEEE TBME 53(6); Hashemi et al. 2010, J Cataract
# Refract Surg 36); adult axial length 23.5 +- 1 mm (radius +- 0.05 cm).
KAPPA_H_DEG = (5.0, 1.5, 1.5, 8.5)  # mean, SD, clip low, clip high
KAPPA_V_DEG = (1.0, 1.5, -3.5, 4.5)
KAPPA_EYE_SD_DEG = 0.75  # each eye's own deviation from the person's kappa, per axis
EYEBALL_RADIUS_SD_CM = 0.05


class IdentityError(RuntimeError):
    """A photo could not be turned into an identity (no face found, unknown name)."""


def _load_astronaut() -> np.ndarray:
    import skimage.data

    return np.ascontiguousarray(skimage.data.astronaut()[..., :3])


def _load_grace_hopper() -> np.ndarray:
    import matplotlib.cbook
    from PIL import Image

    with matplotlib.cbook.get_sample_data("grace_hopper.jpg") as f:
        return np.ascontiguousarray(np.asarray(Image.open(f).convert("RGB")))


#: Openly licensed face photos that ship inside registry packages (the only two found).
PHOTOS = {"astronaut": _load_astronaut, "grace_hopper": _load_grace_hopper}
#: Identities that already wear glasses in their photo (no procedural glasses added).
WEARS_GLASSES = {"grace_hopper"}


@dataclass(frozen=True)
class Identity:
    """A face lifted from one photo (see module doc).

    ``vertices`` (468, 3) are in the head frame (cm) at a 1.2 cm iris; ``photo_px`` (468, 2) the
    matching photo pixels; ``head_to_photo`` maps head-frame points (cm, same scale) to photo px.
    """

    name: str
    photo: np.ndarray  # (H, W, 3) uint8 RGB
    landmarks_px: np.ndarray  # (478, 3) MediaPipe on the photo
    vertices: np.ndarray  # (468, 3) head frame, cm
    photo_px: np.ndarray  # (468, 2)
    _to_photo: tuple = field(repr=False)  # (A (2,3), b (2,)): photo_xy = A @ X + b

    def head_to_photo(self, X: np.ndarray) -> np.ndarray:
        A, b = self._to_photo
        return np.asarray(X, dtype=np.float64) @ A.T + b


def _iris_diameter_px(lm: np.ndarray) -> float:
    d = []
    for a, b, c, e in IRIS_RINGS.values():
        d += [np.linalg.norm(lm[a, :2] - lm[c, :2]), np.linalg.norm(lm[b, :2] - lm[e, :2])]
    return float(np.mean(d))


@functools.lru_cache(maxsize=8)
def load_identity(name: str, depth_blend: float = 0.5) -> Identity:
    """Build (and cache) the identity for a package-shipped photo (see :data:`PHOTOS`), or the
    painted identity ``painted<K>`` (:mod:`.painted`).

    ``depth_blend`` is the weight of MediaPipe's own depth against the canonical face's (0..1).
    """
    from .painted import is_painted, painted_identity

    if is_painted(name):
        return painted_identity(name)
    if name not in PHOTOS:
        raise IdentityError(f"unknown identity {name!r}; known: {sorted(PHOTOS)} and painted<K> (training/synth/painted.py)")
    photo = PHOTOS[name]()
    from webeyetrack.landmarks import FaceLandmarker

    with FaceLandmarker(static_image_mode=True, max_num_faces=1) as fl:
        res = fl.detect(photo)
    if not res.face_present:
        raise IdentityError(f"MediaPipe finds no face in the {name} photo")
    lm = res.landmarks_px
    fm = FaceModel.load()
    sel, w = fm.procrustes_ids, fm.procrustes_weights
    R, s, t = weighted_procrustes(fm.vertices[sel], lm[sel], w)
    X = (lm[:468] - t) @ R / s  # R^T (L - t) / s, row-wise
    X[:, 2] = fm.vertices[:, 2] + depth_blend * (X[:, 2] - fm.vertices[:, 2])
    k = constants.IRIS_DIAMETER_CM / (_iris_diameter_px(lm) / s)
    X = X * k
    R0, _s0, t0 = weighted_procrustes(fm.vertices[sel], X[sel], w)
    Xh = (X - t0) @ R0
    # photo_xy = (s R (R0 Xh + t0) / k + t)[:2]
    M = (s / k) * R @ R0
    b = (s / k) * R @ t0 + t
    return Identity(name, photo, lm, Xh, lm[:468, :2].copy(), (M[:2], b[:2]))


# --- procedural variation --------------------------------------------------------------------------

#: Target skin colours (linear-ish sRGB), light to dark.
SKIN_TONES = np.array([
    (246, 214, 190), (235, 195, 165), (222, 172, 138), (198, 140, 105), (172, 115, 80),
    (140, 90, 62), (105, 68, 48), (78, 52, 38),
], dtype=np.float64)
IRIS_COLOURS = {
    "dark_brown": (58, 34, 20), "brown": (98, 58, 30), "hazel": (122, 96, 52), "green": (78, 110, 62),
    "blue": (72, 112, 165), "grey_blue": (112, 132, 150), "grey": (118, 118, 112), "amber": (150, 100, 40),
}


@dataclass(frozen=True)
class Variation:
    """Procedural changes to an identity; every length in cm, angles in degrees."""

    index: int
    scale_xyz: tuple[float, float, float] = (1.0, 1.0, 1.0)
    jaw: float = 0.0  # relative widening of the lower face
    nose_cm: float = 0.0  # nose bridge/tip protrusion change
    eye_width: float = 0.0  # relative change of the eye opening width
    lid_open_cm: float = 0.0  # upper lid raised (+) or lowered (-) at rest
    iris_diameter_cm: float = constants.IRIS_DIAMETER_CM
    skin_tone: tuple[float, float, float] | None = None  # target RGB; None keeps the photo's
    skin_mix: float = 0.0
    brow_gain: float = 1.0  # <1 darker/thicker brows
    iris_rgb: tuple[float, float, float] = IRIS_COLOURS["brown"]
    iris_seed: int = 0
    pupil_radius_cm: float = 0.2
    kappa_deg: tuple[float, float] = (3.5, 0.5)  # (horizontal, vertical) visual vs optical axis
    kappa_eye_deg: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))  # (right, left)
    eyeball_radius_cm: float = EYEBALL_RADIUS_CM
    sclera_rgb: tuple[float, float, float] = (228, 222, 214)
    glasses: dict | None = None

    @classmethod
    def sample(cls, index: int, identity_name: str, seed: int = 0) -> Variation:
        """Variation ``index`` of an identity (deterministic; index 0 = the photo as it is)."""
        if index == 0:
            return cls(index=0)
        rng = np.random.default_rng([seed, index, sum(map(ord, identity_name))])
        glasses = None
        if identity_name not in WEARS_GLASSES and rng.random() < 0.3:
            # Sizes of real adult frames (the "lens width" and "bridge" printed on a frame's arm,
            # 40-58 mm and 14-22 mm; lens heights 28-45 mm). Until renderer version 4 the lenses
            # were 2.2-2.8 by 1.5-2.2 cm, half of that: their rims cut across the eye corners and
            # their arms started inside the eye patch. The bridge comes from its own generator so
            # that the draws after it (and every variation without glasses) stay as they were.
            glasses = {
                "shape": str(rng.choice(["round", "rect"])),
                "rgb": tuple(float(c) for c in rng.choice([(20, 20, 20), (70, 45, 25), (150, 150, 155), (110, 20, 20)])),
                "width_cm": float(rng.uniform(4.2, 5.6)),
                "height_cm": float(rng.uniform(2.9, 4.2)),
                "thickness_cm": float(rng.uniform(0.08, 0.18)),
                "bridge_cm": float(np.random.default_rng([seed, index, sum(map(ord, identity_name)), 1]).uniform(1.5, 2.2)),
            }
        colour = list(IRIS_COLOURS.values())[int(rng.integers(len(IRIS_COLOURS)))]
        return cls(
            index=index,
            scale_xyz=tuple(float(v) for v in rng.uniform([0.92, 0.92, 0.85], [1.08, 1.08, 1.15])),
            jaw=float(rng.uniform(-0.12, 0.12)),
            nose_cm=float(rng.uniform(-0.3, 0.35)),
            eye_width=float(rng.uniform(-0.07, 0.07)),
            lid_open_cm=float(rng.uniform(-0.05, 0.06)),
            iris_diameter_cm=float(rng.uniform(1.12, 1.28)),
            skin_tone=tuple(float(c) for c in SKIN_TONES[int(rng.integers(len(SKIN_TONES)))]),
            skin_mix=float(rng.uniform(0.5, 0.95)),
            brow_gain=float(rng.uniform(0.55, 1.05)),
            iris_rgb=tuple(float(c) * rng.uniform(0.85, 1.15) for c in colour),
            iris_seed=int(rng.integers(1 << 30)),
            pupil_radius_cm=float(rng.uniform(0.14, 0.28)),
            kappa_deg=(_clipped_normal(rng, KAPPA_H_DEG), _clipped_normal(rng, KAPPA_V_DEG)),
            kappa_eye_deg=tuple(tuple(float(d) for d in rng.normal(0.0, KAPPA_EYE_SD_DEG, 2)) for _ in range(2)),
            eyeball_radius_cm=float(np.clip(rng.normal(EYEBALL_RADIUS_CM, EYEBALL_RADIUS_SD_CM),
                                            EYEBALL_RADIUS_CM - 3 * EYEBALL_RADIUS_SD_CM,
                                            EYEBALL_RADIUS_CM + 3 * EYEBALL_RADIUS_SD_CM)),
            sclera_rgb=tuple(float(c) for c in rng.uniform([212, 204, 195], [240, 236, 230])),
            glasses=glasses,
        )


def _clipped_normal(rng: np.random.Generator, spec: tuple[float, float, float, float]) -> float:
    mean, sd, lo, hi = spec
    return float(np.clip(rng.normal(mean, sd), lo, hi))


@dataclass
class EyeModel:
    """One eyeball in the head frame (cm)."""

    center: np.ndarray  # (3,) rotation centre
    radius: float
    iris_radius: float
    upper: np.ndarray  # vertex ids of the upper lid contour (9)
    lower: np.ndarray  # (9)
    ring1: np.ndarray  # (7)
    ring2: np.ndarray  # (7)
    lower_ring1: np.ndarray  # (7)
    temporal_sign: float  # +1 if the subject's temporal side is head +x (left eye), else -1


@dataclass
class Subject:
    """Identity x variation, ready to render. All geometry in the head frame, cm."""

    name: str  # e.g. "astronaut-v007"
    identity: str
    variation: Variation
    vertices: np.ndarray  # (V, 3): 468 face vertices then the head rings
    src_px: np.ndarray  # (V, 2) texture coordinates in ``texture`` (px)
    alpha: np.ndarray  # (V,) opacity
    triangles: np.ndarray  # (T, 3)
    kind: np.ndarray  # (T,) KIND_*
    texture: np.ndarray  # (H, W, 3) uint8 RGB (the photo with skin tone / brows applied)
    eyes: dict  # {"right": EyeModel, "left": EyeModel}
    iris_texture: np.ndarray  # (A, Rr) float32 multiplicative iris pattern (angle x radius)
    face_width_cm: float  # landmarks 127-356 distance, as the estimator defines it


def _deform(X: np.ndarray, var: Variation, eye_mid: dict) -> np.ndarray:
    """Smooth face-shape deformation in the head frame (cm)."""
    X = X.copy()
    sx, sy, sz = var.scale_xyz
    nose_y = X[ids.NOSE_TIP, 1]
    chin_y = X[152, 1]
    w_jaw = np.clip((X[:, 1] - nose_y) / max(chin_y - nose_y, 1e-6), 0.0, 1.2)
    X[:, 0] *= 1.0 + var.jaw * w_jaw
    # Nose: a smooth bump on the front of the face around the midline between the eyes and the tip.
    front = np.clip((X[:, 2] - X[:, 2].max()) / (X[:, 2].min() - X[:, 2].max()), 0.0, 1.0)
    bump = np.exp(-(X[:, 0] ** 2) / (2 * 0.9**2)) * np.exp(-((X[:, 1] - (nose_y - 1.5)) ** 2) / (2 * 2.0**2))
    X[:, 2] -= var.nose_cm * bump * front
    # Eye width about each eye's centre, fading out over 1.5 cm.
    for mid in eye_mid.values():
        d = np.linalg.norm(X[:, :2] - mid[:2], axis=1)
        wgt = np.clip(1.0 - (d - 1.4) / 1.5, 0.0, 1.0)
        X[:, 0] += var.eye_width * (X[:, 0] - mid[0]) * wgt
    X *= np.array([sx, sy, sz])
    return X


def _iris_texture(seed: int, n_angle: int = 128, n_radius: int = 32) -> np.ndarray:
    rng = np.random.default_rng(seed)
    streaks = rng.normal(0.0, 1.0, (n_angle, 1)).repeat(n_radius, axis=1)
    streaks = cv2.GaussianBlur(streaks.astype(np.float32), (0, 0), sigmaX=0.6, sigmaY=1.2)
    fine = cv2.GaussianBlur(rng.normal(0.0, 1.0, (n_angle, n_radius)).astype(np.float32), (0, 0), 0.8)
    r = np.linspace(0.0, 1.0, n_radius, dtype=np.float32)[None, :]
    collarette = 1.0 + 0.25 * np.exp(-((r - 0.38) ** 2) / (2 * 0.06**2))
    limbal = 1.0 - 0.55 * np.clip((r - 0.82) / 0.18, 0.0, 1.0)
    tex = (1.0 + 0.22 * streaks / (streaks.std() + 1e-6) + 0.08 * fine / (fine.std() + 1e-6)) * collarette * limbal
    return np.clip(tex, 0.2, 2.0).astype(np.float32)


def _retexture(ident: Identity, var: Variation) -> np.ndarray:
    """The photo with the variation's skin tone and brows applied (face region only)."""
    img = ident.photo.astype(np.float32)
    if var.skin_tone is None and var.brow_gain == 1.0:
        return ident.photo
    lm = ident.landmarks_px
    h, w = img.shape[:2]
    iris_px = _iris_diameter_px(lm)
    if var.skin_tone is not None and var.skin_mix > 0:
        mask = np.zeros((h, w), np.float32)
        cv2.fillPoly(mask, [np.round(lm[list(FACE_OVAL), :2]).astype(np.int32)], 1.0)
        mask = cv2.GaussianBlur(mask, (0, 0), max(1.0, 1.5 * iris_px))
        cheeks = np.zeros((h, w), np.uint8)
        for c in (50, 280, 205, 425):  # cheek landmarks
            cv2.circle(cheeks, tuple(int(v) for v in lm[c, :2]), max(2, int(iris_px)), 1, -1)
        mean_skin = img[cheeks > 0].mean(axis=0)
        # Luminance and chroma separately bounded, so a bright photo does not blow out.
        gain = np.clip(np.asarray(var.skin_tone, np.float32) / np.maximum(mean_skin, 1.0), 0.35, 1.35)
        toned = img * (1.0 + var.skin_mix * (gain - 1.0))
        img = img + mask[..., None] * (toned - img)
    if var.brow_gain != 1.0:
        bmask = np.zeros((h, w), np.float32)
        for brow in BROWS.values():
            pts = np.round(lm[list(brow), :2]).astype(np.int32)
            cv2.polylines(bmask, [pts], False, 1.0, thickness=max(2, int(0.9 * iris_px)))
        bmask = cv2.GaussianBlur(bmask, (0, 0), max(1.0, 0.35 * iris_px))
        img = img * (1.0 - bmask[..., None] * (1.0 - var.brow_gain))
    return np.clip(img, 0, 255).astype(np.uint8)


def _eye_mid(X: np.ndarray) -> dict:
    return {side: (X[a] + X[b]) / 2.0 for side, (a, b) in EYE_CORNERS.items()}


@functools.lru_cache(maxsize=256)
def make_subject(identity_name: str, variation_index: int, seed: int = 0) -> Subject:
    """Subject ``<identity>-v<index>`` (cached). See :class:`Variation` for what varies."""
    ident = load_identity(identity_name)
    var = Variation.sample(variation_index, identity_name, seed)
    fm = FaceModel.load()
    X = ident.vertices
    # Head rings (in the undeformed identity frame, so their photo pixels are consistent).
    oval = X[list(FACE_OVAL)]
    c = oval.mean(axis=0)
    rings_X, rings_alpha = [], []
    for scale, dz, alpha in HEAD_RINGS:
        P = oval.copy()
        P[:, :2] = c[:2] + (oval[:, :2] - c[:2]) * scale
        P[:, 2] = oval[:, 2] + dz
        rings_X.append(P)
        rings_alpha.append(np.full(len(P), alpha))
    ring_px = ident.head_to_photo(np.concatenate(rings_X))
    h, w = ident.photo.shape[:2]
    ring_px = np.clip(ring_px, 0, [w - 1, h - 1])
    allX = np.concatenate([X] + rings_X)
    src = np.concatenate([ident.photo_px, ring_px])
    alpha = np.concatenate([np.ones(468)] + rings_alpha)
    # Triangles: the canonical mesh, then strips between consecutive loops.
    tris = [fm.triangles]
    kinds = [np.full(len(fm.triangles), KIND_FACE)]
    loops = [np.asarray(FACE_OVAL)] + [468 + i * len(FACE_OVAL) + np.arange(len(FACE_OVAL)) for i in range(len(HEAD_RINGS))]
    n = len(FACE_OVAL)
    for a_loop, b_loop in zip(loops[:-1], loops[1:], strict=True):
        for j in range(n):
            a0, a1, b0, b1 = a_loop[j], a_loop[(j + 1) % n], b_loop[j], b_loop[(j + 1) % n]
            tris.append(np.array([[a0, b0, a1], [a1, b0, b1]]))
            kinds.append(np.full(2, KIND_HEAD))
    T = np.concatenate(tris).astype(np.int64)
    kind = np.concatenate(kinds)
    for side, k in (("right", KIND_EYE_RIGHT), ("left", KIND_EYE_LEFT)):
        es = set(EYE_UPPER[side]) | set(EYE_LOWER[side])
        inside = np.array([all(int(v) in es for v in t) for t in T[: len(fm.triangles)]])
        kind[: len(fm.triangles)][inside] = k
    # Consistent winding: ring triangles take the face's majority orientation (frontal view).
    def signed(tri):
        p = allX[tri][:, :, :2]
        return (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
    face_sign = np.sign(np.median(signed(fm.triangles)))
    ring = kind == KIND_HEAD
    flip = ring & (np.sign(signed(T)) != face_sign)
    T[flip] = T[flip][:, [0, 2, 1]]
    # Shape variation, metric iris scale, then back onto the estimator's head frame.
    Xd = _deform(allX, var, _eye_mid(allX))
    Xd *= var.iris_diameter_cm / constants.IRIS_DIAMETER_CM
    sel, wts = fm.procrustes_ids, fm.procrustes_weights
    R0, _s0, t0 = weighted_procrustes(fm.vertices[sel], Xd[sel], wts)
    Xd = (Xd - t0) @ R0
    # Eyes.
    eyes = {}
    iris_r = var.iris_diameter_cm / 2.0
    for side in ("right", "left"):
        up = np.asarray(EYE_UPPER[side])
        lo = np.asarray(EYE_LOWER[side])
        a, b = EYE_CORNERS[side]
        mid = (Xd[a] + Xd[b]) / 2.0
        lid_c = (Xd[up[4]] + Xd[lo[4]]) / 2.0
        apex_z = min(Xd[up[4], 2], Xd[lo[4], 2]) - 0.02
        center = np.array([mid[0] * 0.5 + lid_c[0] * 0.5, lid_c[1], apex_z + var.eyeball_radius_cm])
        eyes[side] = EyeModel(
            center=center,
            radius=var.eyeball_radius_cm,
            iris_radius=iris_r,
            upper=up,
            lower=lo,
            ring1=np.asarray(UPPER_RING1[side]),
            ring2=np.asarray(UPPER_RING2[side]),
            lower_ring1=np.asarray(LOWER_RING1[side]),
            temporal_sign=1.0 if side == "left" else -1.0,
        )
        # Resting openness of the variation.
        Xd[up[1:-1], 1] -= var.lid_open_cm
        Xd[eyes[side].ring1, 1] -= 0.5 * var.lid_open_cm
    face_width = float(np.linalg.norm(Xd[ids.FACE_LEFT_EDGE] - Xd[ids.FACE_RIGHT_EDGE]))
    return Subject(
        name=f"{identity_name}-v{variation_index:03d}",
        identity=identity_name,
        variation=var,
        vertices=Xd,
        src_px=src,
        alpha=alpha,
        triangles=T,
        kind=kind,
        texture=_retexture(ident, var),
        eyes=eyes,
        iris_texture=_iris_texture(var.iris_seed),
        face_width_cm=face_width,
    )


def parse_subject(name: str, seed: int = 0) -> Subject:
    """``"astronaut-v007"`` -> the subject."""
    try:
        ident, v = name.rsplit("-v", 1)
        return make_subject(ident, int(v), seed)
    except ValueError as exc:
        raise IdentityError(f"bad subject name {name!r}; expected <identity>-v<number>") from exc


def parse_identities(text: str) -> tuple[str, ...]:
    """``"astronaut,painted0-3"`` -> ("astronaut", "painted0", "painted1", "painted2", "painted3");
    every name checked (a photo of :data:`PHOTOS` or ``painted<K>``)."""
    import re

    from .painted import is_painted

    out: list[str] = []
    for part in (p.strip() for p in text.split(",")):
        m = re.fullmatch(r"painted(\d+)-(\d+)", part)
        if m:
            a, b = int(m.group(1)), int(m.group(2))
            if b < a:
                raise IdentityError(f"bad identity range {part!r}: {b} < {a}")
            out += [f"painted{k}" for k in range(a, b + 1)]
        elif part in PHOTOS or is_painted(part):
            out.append(part)
        else:
            raise IdentityError(f"unknown identity {part!r}; known: {sorted(PHOTOS)}, painted<K>, painted<A>-<B>")
    if not out or len(set(out)) != len(out):
        raise IdentityError(f"identities must be a non-empty list without repeats, got {text!r}")
    return tuple(out)


def subject_names(n: int, identities: tuple[str, ...] = tuple(PHOTOS), first_variation: int = 0) -> list[str]:
    """``n`` distinct subject names, alternating identities: astronaut-v000, grace_hopper-v000, ...
    (from variation ``first_variation`` on: e.g. 120 for faces no training set renders)."""
    return [f"{identities[i % len(identities)]}-v{first_variation + i // len(identities):03d}" for i in range(n)]


def eye_kappa_deg(var: Variation, temporal_sign: float) -> tuple[float, float]:
    """(horizontal, vertical) kappa of one eye (left: ``temporal_sign`` +1), degrees."""
    d = var.kappa_eye_deg[1 if temporal_sign > 0 else 0]
    return var.kappa_deg[0] + d[0], var.kappa_deg[1] + d[1]


def kappa_rotation(var: Variation, temporal_sign: float) -> np.ndarray:
    """Head-frame rotation taking the visual axis to the optical axis of one eye.

    The optical axis points ``kappa_h`` temporally (and ``kappa_v`` up) of the visual axis, the
    person's kappa plus that eye's own deviation. Gaze directions in the head frame point towards
    -z (out of the face).
    """
    kh, kv = (math.radians(a) for a in eye_kappa_deg(var, temporal_sign))
    # Rotation about head y by angle a moves a -z vector towards -sin(a) x; temporal = sign * x.
    a = -temporal_sign * kh
    Ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    # Rotation about head x by b moves a -z vector towards +sin(b) y; up = -y.
    b = -kv
    Rx = np.array([[1, 0, 0], [0, math.cos(b), -math.sin(b)], [0, math.sin(b), math.cos(b)]])
    return Ry @ Rx
