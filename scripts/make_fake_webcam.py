"""Write a short fake-webcam clip (YUV4MPEG2, I420) of a real face for Chromium's fake camera.

Chromium plays the file in a loop as the camera when started with
``--use-fake-device-for-media-stream --use-file-for-fake-video-capture=OUT.y4m``. The face is
scikit-image's ``astronaut`` photo (it ships inside the scikit-image wheel, nothing is downloaded),
placed on a grey background with a small synthetic motion: a slow sub-pixel drift and a gentle
zoom, so that trackers see a moving, always-visible face.

    .venv/bin/python scripts/make_fake_webcam.py OUT.y4m [--frames 24] [--size 640x480] [--fps 15]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import cv2
import numpy as np


def astronaut_rgb() -> np.ndarray:
    """scikit-image's astronaut photo, (512, 512, 3) uint8 RGB."""
    from skimage import data

    return data.astronaut()


def frame_at(face: np.ndarray, k: int, n: int, width: int, height: int) -> np.ndarray:
    """Frame ``k`` of ``n``: the face scaled to fit the frame height, shifted/zoomed slightly.

    Motion per loop: horizontal drift of +-12 px, vertical +-6 px, zoom 0.95..1.05 (all smooth and
    periodic, so the clip loops without a jump).
    """
    phase = 2.0 * math.pi * k / max(n, 1)
    base = height / face.shape[0]
    zoom = base * (1.0 + 0.05 * math.sin(phase))
    dx = 12.0 * math.sin(phase)
    dy = 6.0 * math.sin(2.0 * phase)
    # Affine map from face-image pixels to frame pixels: scale about the face centre, then centre.
    cx_f, cy_f = (face.shape[1] - 1) / 2.0, (face.shape[0] - 1) / 2.0
    cx, cy = (width - 1) / 2.0 + dx, (height - 1) / 2.0 + dy
    m = np.array([[zoom, 0.0, cx - zoom * cx_f], [0.0, zoom, cy - zoom * cy_f]], dtype=np.float64)
    return cv2.warpAffine(
        face, m, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=(128, 128, 128)
    )


def write_y4m(path: Path, frames: list[np.ndarray], fps: int) -> None:
    """Write RGB frames as a YUV4MPEG2 file with 4:2:0 chroma (``C420jpeg``), progressive."""
    h, w = frames[0].shape[:2]
    if w % 2 or h % 2:
        raise ValueError(f"I420 needs even frame sizes, got {w}x{h}")
    with open(path, "wb") as f:
        f.write(f"YUV4MPEG2 W{w} H{h} F{fps}:1 Ip A1:1 C420jpeg\n".encode("ascii"))
        for rgb in frames:
            yuv = cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV_I420)  # (h*3/2, w): Y plane, then U, then V
            f.write(b"FRAME\n")
            f.write(np.ascontiguousarray(yuv).tobytes())


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 640x480, got {text!r}") from None
    if w < 64 or h < 64 or w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"size must be even and at least 64x64, got {text!r}")
    return w, h


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="output .y4m file")
    ap.add_argument("--frames", type=int, default=24, help="number of frames (default 24)")
    ap.add_argument("--size", type=parse_size, default=(640, 480), help="WIDTHxHEIGHT (default 640x480)")
    ap.add_argument("--fps", type=int, default=15, help="frame rate (default 15)")
    args = ap.parse_args(argv)
    if args.frames < 1 or args.fps < 1:
        ap.error("--frames and --fps must be positive")
    width, height = args.size
    face = astronaut_rgb()
    frames = [frame_at(face, k, args.frames, width, height) for k in range(args.frames)]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_y4m(args.out, frames, args.fps)
    print(f"wrote {args.out} ({args.frames} frames, {width}x{height} @ {args.fps} fps)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
