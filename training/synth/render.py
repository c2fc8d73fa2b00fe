"""Re-pose a :class:`~.identity.Subject` with a pinhole camera and render one frame.

Method: the subject's mesh (head frame, cm) goes to the camera frame with ``X_cam = R @ X + t``
and is projected with the intrinsics. Triangles are rasterised in painter's order (far to near;
back faces of the face culled) into a triangle-id buffer; every covered pixel then samples the
texture through its triangle's affine map (image px -> photo px), i.e. a per-triangle affine warp
done for all triangles in one ``cv2.remap``. Opacity and Lambert shading are interpolated per
vertex the same way. Pixels of the eye-opening triangles are ray-cast onto the eyeballs
(:func:`.eyes.shade_eye`), so the lids occlude the eyes by construction.

Gaze: both eyes' visual axes go from their rotation centres to the same 3D target (vergence);
each optical axis is its visual axis turned by the subject's kappa. The upper lid follows the
eye's elevation; ``blink`` (0 open .. 1 closed) closes it onto the lower lid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from webeyetrack.geometry.camera import Intrinsics

from .eyes import EyeAppearance, elevation, iris_points, move_lids, shade_eye
from .identity import KIND_EYE_LEFT, KIND_EYE_RIGHT, KIND_FACE, KIND_HEAD, Subject, kappa_rotation

#: Bumped whenever the same script renders different pixels, so cached sessions are rendered again
#: (``webeyetrack synth session --reuse``). 2: the glasses' rims as sub-pixel coverage (:func:`_stroke`);
#: 3: sessions' WebM encoded deterministically (the same frames decode from every render);
#: 4: glasses of real size, placed from their bridge, arms from a hinge at the rim's upper outer
#: corner back along the side of the head (:func:`_draw_glasses`).
RENDER_VERSION = 4
SIDES = ("right", "left")
#: Indices of the iris points in the 478 topology (centre + 4 ring points per eye).
IRIS_IDS = {"right": (468, 469, 470, 471, 472), "left": (473, 474, 475, 476, 477)}


@dataclass(frozen=True)
class Lighting:
    """Scene light. ``direction``: unit vector from the face towards the light, camera frame."""

    direction: tuple[float, float, float] = (0.0, -0.4, -0.92)
    ambient: float = 0.7
    strength: float = 0.3
    rgb_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    #: Position of the point light that makes the corneal glint (camera frame, cm); default the
    #: screen centre below a top-mounted camera.
    glint_pos_cm: tuple[float, float, float] = (0.0, 10.5, 0.0)


@dataclass
class RenderResult:
    """One rendered frame and its exact geometry (camera frame, cm; pixels)."""

    image: np.ndarray  # (H, W, 3) uint8 RGB, clean (before webcam degradation)
    mesh_cm: np.ndarray  # (478, 3) camera frame, MediaPipe topology (iris points from the eyeballs)
    mesh_px: np.ndarray  # (478, 2)
    eye_centers_cm: dict  # eyeball rotation centres {"right", "left"} (3,)
    gaze_dir: dict  # visual axes (unit, camera frame)
    optical_axis: dict  # optical axes (unit, camera frame)
    iris_px: dict  # {"right": (2,), "left": (2,)} projected iris (limbus-circle) centres
    iris_diameter_px: float
    face_bbox: tuple[int, int, int, int]  # x0, y0, x1, y1 of the rendered head
    extras: dict = field(default_factory=dict)


_NORMALS: dict[str, np.ndarray] = {}
#: Head-frame forward (out of the face).
_FORWARD = np.array([0.0, 0.0, -1.0])


def _inv3(M: np.ndarray) -> np.ndarray:
    """Inverses of a stack of 3x3 matrices (U, 3, 3) by the adjugate (faster than LAPACK here)."""
    c0, c1, c2 = M[:, :, 0], M[:, :, 1], M[:, :, 2]
    r0, r1, r2 = np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)
    det = np.einsum("ij,ij->i", c0, r0)
    return np.stack([r0, r1, r2], axis=1) / det[:, None, None]


def _shortest_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation matrix taking unit vector ``a`` onto unit vector ``b`` about ``a x b``."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a @ b)
    if s < 1e-12:
        return np.eye(3)
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _vertex_normals(subject: Subject) -> np.ndarray:
    """Outward unit vertex normals in the head frame (cached per subject)."""
    if subject.name in _NORMALS and len(_NORMALS[subject.name]) == len(subject.vertices):
        return _NORMALS[subject.name]
    X, T = subject.vertices, subject.triangles
    fn = np.cross(X[T[:, 1]] - X[T[:, 0]], X[T[:, 2]] - X[T[:, 0]])
    vn = np.zeros_like(X)
    for k in range(3):
        np.add.at(vn, T[:, k], fn)
    vn /= np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-9)
    if vn[4, 2] > 0:  # the nose tip's normal must point out of the face (head -z)
        vn = -vn
    _NORMALS[subject.name] = vn
    return vn


def eye_geometry(subject: Subject, R: np.ndarray, t: np.ndarray, target_cm: np.ndarray) -> dict:
    """Per eye: rotation centre, visual axis, optical axis (camera frame) and the optical axis in
    the head frame."""
    out = {}
    for side in SIDES:
        eye = subject.eyes[side]
        c = R @ eye.center + t
        v = np.asarray(target_cm, dtype=np.float64) - c
        v /= np.linalg.norm(v)
        v_h = R.T @ v
        # kappa is fixed in the eyeball: turn the resting optical axis with the eye (the shortest
        # rotation taking head-forward onto the visual axis, Listing's law).
        o_rest = kappa_rotation(subject.variation, eye.temporal_sign) @ _FORWARD
        o_h = _shortest_rotation(_FORWARD, v_h) @ o_rest
        out[side] = {"center": c, "visual": v, "optical": R @ o_h, "optical_head": o_h}
    return out


def render(
    subject: Subject,
    intr: Intrinsics,
    R: np.ndarray,
    t_cm: np.ndarray,
    target_cm: np.ndarray,
    *,
    blink: float | tuple[float, float] = 0.0,
    pupil_scale: float = 1.0,
    lighting: Lighting | None = None,
    background: np.ndarray | None = None,
) -> RenderResult:
    """Render ``subject`` with head pose ``(R, t_cm)`` (head -> camera, cm) looking at the
    camera-frame point ``target_cm`` (cm). ``background`` is an (H, W, 3) uint8 image (grey if
    None). ``blink`` is one value or (right, left)."""
    R = np.asarray(R, dtype=np.float64)
    t = np.asarray(t_cm, dtype=np.float64).reshape(3)
    light = lighting or Lighting()
    W, H = intr.width, intr.height
    blinks = dict(zip(SIDES, (blink, blink) if np.isscalar(blink) else blink, strict=True))
    geo = eye_geometry(subject, R, t, target_cm)
    X = subject.vertices.copy()
    for side in SIDES:
        move_lids(X, subject.eyes[side], elevation(geo[side]["optical_head"]), float(blinks[side]))
    Xc = X @ R.T + t
    if np.any(Xc[:, 2] <= 1.0):
        raise ValueError("part of the head is behind (or too close to) the camera")
    uv = np.stack([intr.fx * Xc[:, 0] / Xc[:, 2] + intr.cx, intr.fy * Xc[:, 1] / Xc[:, 2] + intr.cy], axis=1)

    T = subject.triangles
    p = uv[T]  # (T, 3, 2)
    area = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
    is_face = subject.kind != KIND_HEAD
    face_sign = np.sign(np.median(area[subject.kind == KIND_FACE]))
    keep = (np.abs(area) > 1e-4) & (~is_face | (np.sign(area) == face_sign))
    lo = np.floor(uv.min(axis=0)).astype(int)
    hi = np.ceil(uv.max(axis=0)).astype(int) + 1
    x0, y0 = max(lo[0], 0), max(lo[1], 0)
    x1, y1 = min(hi[0], W), min(hi[1], H)
    out = background.copy() if background is not None else np.full((H, W, 3), 128, np.uint8)
    if out.shape != (H, W, 3):
        raise ValueError(f"background must be {(H, W, 3)}, got {out.shape}")

    vn = _vertex_normals(subject) @ R.T
    ldir = np.asarray(light.direction, dtype=np.float64)
    ldir /= np.linalg.norm(ldir)
    shade = light.ambient + light.strength * np.clip(vn @ ldir, 0.0, 1.0)
    shade /= np.mean(shade[:468])

    eye_px: dict[str, int] = {"right": 0, "left": 0}
    if x1 > x0 and y1 > y0:
        bw, bh = x1 - x0, y1 - y0
        idx = np.nonzero(keep)[0]
        order = idx[np.argsort(-Xc[T[idx]][:, :, 2].mean(axis=1))]
        ids_buf = np.zeros((bh, bw), np.int32)
        pts = np.round((p - [x0, y0]) * 16.0).astype(np.int32)
        for i in order:
            cv2.fillConvexPoly(ids_buf, pts[i], int(i) + 1, lineType=cv2.LINE_8, shift=4)
        ys, xs = np.nonzero(ids_buf)
        tri = ids_buf[ys, xs] - 1
        # Affine maps pixel -> barycentric, per used triangle.
        used, inv_idx = np.unique(tri, return_inverse=True)
        P = np.concatenate([p[used].transpose(0, 2, 1), np.ones((len(used), 1, 3))], axis=1)  # (U, 3, 3)
        Minv = _inv3(P)
        vt = T[used]
        attr = np.stack(
            [subject.src_px[vt][:, :, 0], subject.src_px[vt][:, :, 1], subject.alpha[vt], shade[vt]], axis=1
        )  # (U, 4, 3)
        coef = attr @ Minv  # (U, 4, 3)
        c = coef[inv_idx]
        gx = (xs + x0).astype(np.float64)
        gy = (ys + y0).astype(np.float64)
        vals = c[:, :, 0] * gx[:, None] + c[:, :, 1] * gy[:, None] + c[:, :, 2]
        map_x = np.full((bh, bw), -10.0, np.float32)
        map_y = np.full((bh, bw), -10.0, np.float32)
        map_x[ys, xs] = vals[:, 0]
        map_y[ys, xs] = vals[:, 1]
        face = cv2.remap(subject.texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        face = face.astype(np.float32)
        alpha = np.zeros((bh, bw), np.float32)
        alpha[ys, xs] = np.clip(vals[:, 2], 0.0, 1.0)
        sh = np.ones((bh, bw), np.float32)
        sh[ys, xs] = vals[:, 3]
        face *= sh[..., None]
        # Eyes.
        kinds = subject.kind[tri]
        var = subject.variation
        iris_diam_px = 0.0
        for side, kcode in (("right", KIND_EYE_RIGHT), ("left", KIND_EYE_LEFT)):
            sel = kinds == kcode
            if not np.any(sel):
                continue
            eye = subject.eyes[side]
            app = EyeAppearance(
                iris_rgb=np.asarray(var.iris_rgb, np.float64),
                sclera_rgb=np.asarray(var.sclera_rgb, np.float64),
                iris_texture=subject.iris_texture,
                pupil_radius=float(np.clip(var.pupil_radius_cm * pupil_scale, 0.08, 0.9 * eye.iris_radius)),
                iris_radius=eye.iris_radius,
                radius=eye.radius,
            )
            ex, ey = gx[sel], gy[sel]
            rays = np.stack([(ex - intr.cx) / intr.fx, (ey - intr.cy) / intr.fy, np.ones(len(ex))], axis=1)
            up_cam = R @ np.array([0.0, -1.0, 0.0])
            col = shade_eye(rays, geo[side]["center"], geo[side]["optical"], app, up_cam,
                            np.asarray(light.glint_pos_cm, np.float64), ldir)
            # Soft shadow under the upper lid.
            lid = uv[eye.upper]
            order_u = np.argsort(lid[:, 0])
            y_lid = np.interp(ex, lid[order_u, 0], lid[order_u, 1])
            d_iris = 2 * eye.iris_radius * intr.fx / geo[side]["center"][2]
            iris_diam_px = max(iris_diam_px, d_iris)
            col *= (1.0 - 0.45 * np.exp(-np.maximum(ey - y_lid, 0.0) / max(0.15 * d_iris, 0.3)))[:, None]
            face[ys[sel], xs[sel]] = col.astype(np.float32)
            eye_px[side] = int(len(ex))
        face *= np.asarray(light.rgb_gain, np.float32)
        # Anti-aliased silhouette without dark halos: only shrink the coverage smoothly.
        soft = cv2.GaussianBlur(alpha, (5, 5), 0.8)
        alpha = np.minimum(alpha, soft)[..., None]
        roi = out[y0:y1, x0:x1].astype(np.float32)
        out[y0:y1, x0:x1] = np.clip(roi * (1 - alpha) + face * alpha, 0, 255).astype(np.uint8)
        _draw_lashes(out, uv, subject, intr, geo)
        if subject.variation.glasses:
            _draw_glasses(out, subject, intr, R, t)

    # Ground truth in the 478 topology.
    mesh = np.zeros((478, 3))
    mesh[:468] = Xc[:468]
    iris_px, iris_d = {}, []
    for side in SIDES:
        eye = subject.eyes[side]
        up_cam = R @ np.array([0.0, -1.0, 0.0])
        pts = iris_points(geo[side]["center"], geo[side]["optical"], eye.radius, eye.iris_radius, up_cam)
        mesh[list(IRIS_IDS[side])] = pts
    mesh_px = np.stack([intr.fx * mesh[:, 0] / mesh[:, 2] + intr.cx, intr.fy * mesh[:, 1] / mesh[:, 2] + intr.cy], axis=1)
    for side in SIDES:
        i = IRIS_IDS[side]
        iris_px[side] = mesh_px[i[0]]
        iris_d += [np.linalg.norm(mesh_px[i[1]] - mesh_px[i[3]]), np.linalg.norm(mesh_px[i[2]] - mesh_px[i[4]])]
    return RenderResult(
        image=out,
        mesh_cm=mesh,
        mesh_px=mesh_px,
        eye_centers_cm={s: geo[s]["center"] for s in SIDES},
        gaze_dir={s: geo[s]["visual"] for s in SIDES},
        optical_axis={s: geo[s]["optical"] for s in SIDES},
        iris_px=iris_px,
        iris_diameter_px=float(np.mean(iris_d)),
        face_bbox=(int(x0), int(y0), int(x1), int(y1)),
        extras={"blink": {s: float(blinks[s]) for s in SIDES}, "eye_pixels": eye_px},
    )


def _draw_lashes(img: np.ndarray, uv: np.ndarray, subject: Subject, intr: Intrinsics, geo: dict) -> None:
    for side in SIDES:
        eye = subject.eyes[side]
        z = geo[side]["center"][2]
        th = max(1, int(round(0.09 * intr.fx / z)))
        pts = np.round(uv[eye.upper] * 4).astype(np.int32)
        cv2.polylines(img, [pts], False, (40, 28, 24), thickness=th, lineType=cv2.LINE_AA, shift=2)


#: Supersampling of :func:`_stroke`'s coverage mask: widths resolve to 1 / STROKE_SS px.
STROKE_SS = 4


def _stroke(img: np.ndarray, lines: list[tuple[np.ndarray, bool]], rgb, width_px: float) -> None:
    """Draw polylines ``lines`` ((points (n, 2) in image px, closed), ...) of one colour, ``width_px``
    wide, as coverage: the lines are drawn on a mask STROKE_SS times finer than the image over their
    bounding box and the mask is area-averaged down to an alpha. Unlike ``cv2.polylines``, whose
    thickness is a whole number of pixels, the stroke's ink changes smoothly with its width, so a
    rim 0.17 cm thick does not jump from 2 px to 1 px when the head moves from 60 to 66 cm
    (a jump the eye patch, and everything fitted on it, would see as a change of face).
    Hand-written: OpenCV has no sub-pixel line width."""
    if width_px <= 0 or not lines:
        return
    H, W = img.shape[:2]
    pts = np.concatenate([P for P, _ in lines])
    pad = width_px + 2.0
    x0, y0 = (max(int(np.floor(pts[:, k].min() - pad)), 0) for k in (0, 1))
    x1 = min(int(np.ceil(pts[:, 0].max() + pad)) + 1, W)
    y1 = min(int(np.ceil(pts[:, 1].max() + pad)) + 1, H)
    if x1 <= x0 or y1 <= y0:
        return
    ss = STROKE_SS
    centre = np.zeros(((y1 - y0) * ss, (x1 - x0) * ss), np.uint8)
    for P, closed in lines:
        # image px (pixel centres at integers) -> fine px, in 1/4 units for cv2's shift=2
        q = ((np.asarray(P, np.float64) - [x0, y0] + 0.5) * ss - 0.5) * 4
        cv2.polylines(centre, [np.round(q).astype(np.int32)], closed, 255, 1, cv2.LINE_8, shift=2)
    # distance of every fine px to the centre lines; inside within half the width (a one-sample
    # soft edge keeps the width continuous), then area-averaged to the image's pixels
    d = cv2.distanceTransform(255 - centre, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    half = width_px * ss / 2.0
    inside = np.clip(half - d + 0.5, 0.0, 1.0) * min(1.0, 2.0 * half)
    alpha = cv2.resize(inside, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)[..., None]
    roi = img[y0:y1, x0:x1].astype(np.float32)
    img[y0:y1, x0:x1] = np.clip(roi * (1 - alpha) + np.asarray(rgb, np.float32) * alpha + 0.5, 0, 255).astype(np.uint8)


def glasses_geometry(subject: Subject) -> dict:
    """The spectacles of ``subject`` in its head frame, cm: ``rims`` {side: (n, 3) closed outline},
    ``bridge`` (3, 3) polyline, ``hinges`` and ``ears`` {side: (3,)} (each arm runs hinge -> ear).

    Placed as real frames sit: the lenses' inner edges ``bridge_cm`` apart about the midline, their
    centres 0.3 cm below the eyes' centres and 0.9 cm in front of the corneas; each arm leaves the
    rim at a hinge a third of the way down its outer edge and runs back 9 cm, out to just beyond
    the face's width (``face_width_cm``, temple to temple), to the ear."""
    g = subject.variation.glasses
    wc, hc = g["width_cm"] / 2.0, g["height_cm"] / 2.0
    bridge = g.get("bridge_cm", 1.8)
    a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    if g["shape"] == "round":
        ring = np.stack([np.cos(a) * wc, np.sin(a) * hc], axis=1)
    else:  # superellipse: a rounded rectangle
        ring = np.stack([np.sign(np.cos(a)) * np.abs(np.cos(a)) ** 0.4 * wc, np.sign(np.sin(a)) * np.abs(np.sin(a)) ** 0.4 * hc], axis=1)
    mid_x = 0.5 * (subject.eyes["right"].center[0] + subject.eyes["left"].center[0])

    def edge_point(P, sgn, outward):
        """The rim point on its inner (outward=False) or outer edge, a third of the way down."""
        y = P[:, 1].min() + (P[:, 1].max() - P[:, 1].min()) / 3.0
        cand = np.flatnonzero((P[:, 0] - P[:, 0].mean()) * sgn * (1.0 if outward else -1.0) > 0)
        return P[cand[np.argmin(np.abs(P[cand, 1] - y))]]

    out = {"rims": {}, "hinges": {}, "ears": {}}
    inner = {}
    for side in SIDES:
        e = subject.eyes[side]
        sgn = float(np.sign(e.center[0] - mid_x))  # outward, head frame
        zc = e.center[2] - e.radius - 0.9
        cx = mid_x + sgn * (bridge / 2.0 + wc)
        P = np.column_stack([cx + ring[:, 0], e.center[1] + 0.3 + ring[:, 1], np.full(len(ring), zc)])
        out["rims"][side] = P
        inner[side] = edge_point(P, sgn, False)
        hinge = edge_point(P, sgn, True)
        out["hinges"][side] = hinge
        out["ears"][side] = np.array([sgn * max(abs(hinge[0]) + 0.3, subject.face_width_cm / 2.0 + 0.3), hinge[1] + 0.3, hinge[2] + 9.0])
    r_in, l_in = inner["right"], inner["left"]
    out["bridge"] = np.stack([r_in, (r_in + l_in) / 2 + [0, -0.15, -0.1], l_in])
    return out


def _draw_glasses(img: np.ndarray, subject: Subject, intr: Intrinsics, R: np.ndarray, t: np.ndarray) -> None:
    """Spectacles (:func:`glasses_geometry`) over the rendered face: a faint lens tint inside the
    rims, the rims, the bridge, and the temple arm of each side of the head that faces the camera."""
    g = subject.variation.glasses
    rgb = tuple(int(c) for c in g["rgb"])
    geo = glasses_geometry(subject)

    def proj(P):
        Pc = P @ R.T + t
        return np.stack([intr.fx * Pc[:, 0] / Pc[:, 2] + intr.cx, intr.fy * Pc[:, 1] / Pc[:, 2] + intr.cy], axis=1)

    zmean = float((R @ subject.eyes["right"].center + t)[2])
    width_px = g["thickness_cm"] * intr.fx / zmean  # the rim's projected width, not rounded
    overlay = img.copy()
    for side in SIDES:
        cv2.fillPoly(overlay, [np.round(proj(geo["rims"][side]) * 4).astype(np.int32)], (235, 240, 245), lineType=cv2.LINE_AA, shift=2)
    cv2.addWeighted(overlay, 0.07, img, 0.93, 0, dst=img)
    lines = [(proj(geo["rims"][side]), True) for side in SIDES]
    lines.append((proj(geo["bridge"]), False))
    for side in SIDES:
        hinge = geo["hinges"][side]
        normal_cam = R @ np.array([np.sign(hinge[0] - geo["bridge"][1, 0]), 0.0, 0.0])
        if normal_cam @ (R @ hinge + t) > 0:  # that side of the head faces away from the camera
            continue
        lines.append((proj(np.stack([hinge, geo["ears"][side]])), False))
    _stroke(img, lines, rgb, width_px)


def look_at_rotation(yaw_deg: float, pitch_deg: float, roll_deg: float = 0.0) -> np.ndarray:
    """Head rotation from Euler angles (the geometry core's convention, R = Ry Rx Rz)."""
    from webeyetrack.geometry.head_pose import rotation_from_euler_deg

    return rotation_from_euler_deg(yaw_deg, pitch_deg, roll_deg)
