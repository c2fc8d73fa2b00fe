"""``webeyetrack track VIDEO --calib CALIB.csv --out PRED.csv``: the tracker on a recorded video.

CALIB.csv rows ``t_start_ms,t_end_ms,x,y``: windows in which the person fixated a known normalised
target (one calibration point each). PRED.csv: ``t_ms,x,y,state`` for every frame (``x, y`` empty
unless ``state`` is ``ok``). Frame times are ``index * 1000 / fps``.

Offline, in two passes over the same pipeline as the browser: every frame is measured (landmarks,
geometry, eye patch, embedding); the calibration windows personalise the head (the model card's
procedure, on the eyes-open, still frames of each window); then the personalised head, smoothing
and fixation detection run over all frames in order, calibration frames included.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from webeyetrack import paths


def register(sub: argparse._SubParsersAction) -> None:
    from webeyetrack.cli import add_deprecated_alias

    p = sub.add_parser("track", help="track gaze in a recorded video, calibrated on known targets (PRED.csv)")
    p.add_argument("video", type=Path, help="video file (WebM, MP4, AVI, ... anything FFmpeg/OpenCV decodes)")
    p.add_argument("--calib", type=Path, required=True, help="CSV with rows t_start_ms,t_end_ms,x,y (normalised targets)")
    p.add_argument("--out", type=Path, required=True, help="output CSV: t_ms,x,y,state for every frame")
    p.add_argument("--screen-cm", type=float, nargs=2, metavar=("W", "H"), default=None,
                   help="screen size in cm (default 34 19)")
    p.add_argument("--camera-offset-cm", type=float, default=None,
                   help="camera height above the screen's top edge, cm (default 1)")
    p.add_argument("--focal-px", type=float, default=None, help="camera focal length in px (default: from --hfov-deg)")
    p.add_argument("--hfov-deg", type=float, default=60.0, help="assumed horizontal field of view without --focal-px (default 60)")
    add_deprecated_alias(p, "--fov-deg", "--hfov-deg", "hfov_deg", type=float)
    add_deprecated_alias(p, "--focal", "--focal-px", "focal_px", type=float)
    p.add_argument("--model", type=Path, default=paths.MODELS_TFJS / "blazegaze",
                   help="BlazeGaze export directory with model_card.json and keras/*.h5 (default models_tfjs/blazegaze)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from webeyetrack.cli import CLIError
    from webeyetrack.geometry.screen import Screen
    from webeyetrack.tracker import ModelError, Tracker
    from webeyetrack.tracker.io import (
        TrackInputError,
        read_calib_csv,
        read_video,
        windows_after_end,
        write_pred_csv,
    )

    try:
        windows = read_calib_csv(args.calib)
        fps, frames = read_video(args.video)
        size = {"width_cm": args.screen_cm[0], "height_cm": args.screen_cm[1]} if args.screen_cm else {}
        if args.camera_offset_cm is not None:
            size["camera_offset_cm"] = args.camera_offset_cm
        screen = Screen(**size)
        if args.screen_cm and not (args.screen_cm[0] > 0 and args.screen_cm[1] > 0):
            raise TrackInputError("--screen-cm sizes must be positive")
        tracker = Tracker(model_dir=args.model, screen=screen, focal_px=args.focal_px, hfov_deg=args.hfov_deg)
    except (TrackInputError, ModelError, ValueError) as exc:
        raise CLIError(str(exc)) from exc
    if tracker.model.test_fixture:
        print(f"warning: {tracker.model.card['name']} is a test fixture, not a trained gaze model")
    tracker.collector.keep_all = True  # windows may lie anywhere in the video
    try:
        measurements = [tracker.measure(rgb, t) for _, t, rgb in tqdm(frames, desc="measure", unit="frame")]
    finally:
        tracker.close()
    last_ms = measurements[-1].t if measurements else 0.0
    late = windows_after_end(windows, last_ms)
    if late:
        spans = ", ".join(f"{w.t_start_ms:g}-{w.t_end_ms:g} ms" for w in late)
        raise CLIError(f"{len(late)} of {len(windows)} calibration windows start after the video ends "
                       f"(last frame at {last_ms:.0f} ms): {spans}; CALIB.csv times are ms from the video's first frame")
    per_point = [tracker.add_calibration_point((w.x, w.y), w.t_start_ms, w.t_end_ms, adapt=False) for w in windows]
    result = tracker.personalise(measurements[-1].t if measurements else 0.0)
    if result is None:
        raise CLIError("no usable calibration samples: in every window the face was missing, the eyes closed or the head moving")
    samples = [tracker.emit(m)[0] for m in tqdm(measurements, desc="gaze", unit="frame")]
    write_pred_csv(args.out, samples)
    states = Counter(s.state for s in samples)
    print(f"{len(samples)} frames at {fps:g} fps -> {args.out}; states {dict(states)}")
    print(f"calibration: {sum(1 for n in per_point if n)} of {len(windows)} points usable, samples per point {per_point}; "
          f"loss {result.start_loss:.4f} -> {result.final_loss:.4f} ({result.steps} SGD steps, {result.ms:.0f} ms)")
    return 0
