"""What a webcam adds: backgrounds, lighting and image degradation (blur, noise, gain, white
balance, JPEG). All functions take a numpy ``Generator`` so frames are reproducible from a seed."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from .render import Lighting

#: scikit-image sample photos without faces (animal faces too: the cat distracts the face detector),
#: shipped inside the wheel (used as blurred rooms).
_BACKGROUND_PHOTOS = ("coffee", "rocket", "hubble_deep_field", "immunohistochemistry", "colorwheel")


@functools.lru_cache(maxsize=1)
def _photos() -> tuple[np.ndarray, ...]:
    import skimage.data

    out = []
    for name in _BACKGROUND_PHOTOS:
        try:
            im = np.asarray(getattr(skimage.data, name)())
        except Exception:  # noqa: BLE001 - a sample missing from this scikit-image build
            continue
        if im.ndim == 3 and im.shape[2] >= 3:
            out.append(np.ascontiguousarray(im[..., :3]))
    return tuple(out)


def background(rng: np.random.Generator, width: int, height: int) -> np.ndarray:
    """A varied (H, W, 3) uint8 background: a room-like wall with furniture blocks, a blurred
    photo, or a smooth colour field."""
    kind = rng.choice(["room", "photo", "field"], p=[0.45, 0.35, 0.2])
    # Backgrounds are out of focus: draw them at a quarter of the size, blur, then upscale.
    w4, h4 = max(8, width // 4), max(8, height // 4)
    if kind == "photo" and _photos():
        im = _photos()[int(rng.integers(len(_photos())))]
        h, w = im.shape[:2]
        s = float(rng.uniform(0.5, 1.0))
        cw, ch = int(w * s), int(h * s)
        x, y = int(rng.integers(0, w - cw + 1)), int(rng.integers(0, h - ch + 1))
        small = cv2.resize(im[y : y + ch, x : x + cw], (w4, h4), interpolation=cv2.INTER_AREA)
        if rng.random() < 0.5:
            small = small[:, ::-1]
        small = cv2.GaussianBlur(np.ascontiguousarray(small), (0, 0), float(rng.uniform(0.4, 1.5)))
    elif kind == "room":
        top = rng.uniform(60, 235, 3)
        bottom = top * rng.uniform(0.5, 1.0)
        ramp = np.linspace(0, 1, h4)[:, None, None]
        img = np.broadcast_to(top * (1 - ramp) + bottom * ramp, (h4, w4, 3)).copy()
        for _ in range(int(rng.integers(2, 7))):
            x0, y0 = int(rng.integers(-w4 // 4, w4)), int(rng.integers(0, h4))
            x1, y1 = x0 + int(rng.integers(w4 // 10, w4 // 2)), y0 + int(rng.integers(h4 // 10, h4))
            cv2.rectangle(img, (x0, y0), (x1, y1), tuple(float(c) for c in rng.uniform(20, 240, 3)), -1)
        small = np.clip(cv2.GaussianBlur(img, (0, 0), float(rng.uniform(0.25, 1.0))), 0, 255).astype(np.uint8)
    else:
        base = rng.uniform(50, 210)
        grid = (base + rng.uniform(0.2, 0.6) * (rng.uniform(30, 230, (4, 5, 3)) - base)).astype(np.float32)
        small = np.clip(cv2.resize(grid, (w4, h4), interpolation=cv2.INTER_CUBIC), 0, 255).astype(np.uint8)
    return cv2.resize(small, (width, height), interpolation=cv2.INTER_LINEAR)


def sample_lighting(rng: np.random.Generator) -> Lighting:
    """A light from the front half-space (camera frame), with some colour temperature."""
    az, el = np.radians(rng.uniform(-50, 50)), np.radians(rng.uniform(-10, 55))
    d = np.array([np.sin(az) * np.cos(el), -np.sin(el), -np.cos(az) * np.cos(el)])
    warm = float(rng.uniform(-0.12, 0.12))
    return Lighting(
        direction=tuple(float(v) for v in d),
        ambient=float(rng.uniform(0.45, 0.8)),
        strength=float(rng.uniform(0.2, 0.55)),
        rgb_gain=(1.0 + warm, 1.0, 1.0 - warm),
        glint_pos_cm=(float(rng.uniform(-10, 10)), float(rng.uniform(2, 15)), float(rng.uniform(-5, 0))),
    )


@dataclass(frozen=True)
class Degradation:
    """Webcam image pipeline parameters."""

    blur_sigma_px: float = 0.0
    gain: float = 1.0  # exposure multiplier
    white_balance: tuple[float, float, float] = (1.0, 1.0, 1.0)
    gamma: float = 1.0
    noise_sigma: float = 0.0  # read noise, 8-bit units
    shot_noise: float = 0.0  # signal-dependent noise factor
    jpeg_quality: int | None = None

    @classmethod
    def sample(cls, rng: np.random.Generator, strength: float = 1.0) -> Degradation:
        """Typical laptop-webcam settings; ``strength`` 0 gives a clean image."""
        if strength <= 0:
            return cls()
        s = strength
        return cls(
            blur_sigma_px=float(rng.uniform(0.0, 1.1) * s),
            gain=float(np.exp(rng.normal(0.0, 0.18 * s))),
            white_balance=tuple(float(v) for v in np.exp(rng.normal(0.0, 0.05 * s, 3))),
            gamma=float(np.exp(rng.normal(0.0, 0.1 * s))),
            noise_sigma=float(rng.uniform(0.5, 5.0) * s),
            shot_noise=float(rng.uniform(0.0, 0.6) * s),
            jpeg_quality=int(rng.integers(55, 96)) if rng.random() < 0.8 else None,
        )


_BANK_PAD = 64


@functools.lru_cache(maxsize=4)
def _noise_bank(h: int, w: int) -> np.ndarray:
    """Unit Gaussian noise of shape (h + pad, w + pad, 3), fixed per size."""
    return np.random.default_rng(1234).standard_normal((h + _BANK_PAD, w + _BANK_PAD, 3), dtype=np.float32)


def degrade(img: np.ndarray, deg: Degradation, rng: np.random.Generator) -> np.ndarray:
    """Apply a :class:`Degradation` to an (H, W, 3) uint8 RGB image."""
    out = img
    if deg.blur_sigma_px > 0.05:
        out = cv2.GaussianBlur(out, (0, 0), deg.blur_sigma_px)
    # Gain, white balance and gamma are per-channel point maps: one lookup table per channel.
    levels = np.arange(256, dtype=np.float32)[:, None] * (np.float32(deg.gain) * np.asarray(deg.white_balance, np.float32))
    levels = 255.0 * (np.clip(levels, 0, 255) / 255.0) ** np.float32(deg.gamma)
    lut = np.clip(levels, 0, 255).astype(np.uint8).reshape(256, 1, 3)
    out = cv2.LUT(out, lut)
    if deg.noise_sigma > 0 or deg.shot_noise > 0:
        # Read noise plus signal-dependent shot noise, sigma^2 = read^2 + shot^2 * value; the unit
        # noise is a randomly shifted and signed window of a fixed bank (cheaper than drawing it).
        sig_lut = np.sqrt(deg.noise_sigma**2 + deg.shot_noise**2 * np.arange(256, dtype=np.float32))
        sigma = cv2.LUT(out, np.repeat(sig_lut.astype(np.float32)[:, None], 3, axis=1).reshape(256, 1, 3))
        h, w = out.shape[:2]
        bank = _noise_bank(h, w)
        dy, dx = int(rng.integers(0, _BANK_PAD)), int(rng.integers(0, _BANK_PAD))
        sign = np.float32(1.0 if rng.random() < 0.5 else -1.0)
        noise = bank[dy : dy + h, dx : dx + w]
        out = np.clip(out + (sign * noise) * sigma, 0, 255).astype(np.uint8)
    if deg.jpeg_quality:
        ok, buf = cv2.imencode(".jpg", out[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, int(deg.jpeg_quality)])
        if ok:
            out = np.ascontiguousarray(cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1])
    return out
