"""``webeyetrack synth frames|dataset|session|check`` (heavy imports stay inside the handlers)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("synth", help="synthetic gaze data: frames, training shards, sessions, quality check")
    sub = p.add_subparsers(dest="synth_command", metavar="SYNTH_COMMAND")
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])

    f = sub.add_parser("frames", help="random renders (PNG) + labels.jsonl with exact ground truth")
    f.add_argument("--n", type=int, required=True, help="number of frames")
    f.add_argument("--seed", type=int, default=0)
    f.add_argument("--out", type=Path, required=True, help="output folder")
    _camera_args(f)
    f.add_argument("--subjects", type=int, default=60, help="number of subjects (identity x variation)")
    f.add_argument("--blink-prob", type=float, default=0.05, help="fraction of frames with (partly) closed eyes")
    f.set_defaults(func=_frames)

    c = sub.add_parser("check", help="quality report: MediaPipe detection, iris error, gaze correlation, speed, contact sheet")
    c.add_argument("--n", type=int, default=300, help="frames for detection/iris statistics")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--out", type=Path, default=Path("docs/synth"), help="folder for contact_sheet.png and check.json")
    c.add_argument("--sheet-subjects", type=int, default=60, help="distinct subjects on the contact sheet")
    c.add_argument("--speed-frames", type=int, default=60, help="frames timed for the render speed")
    c.set_defaults(func=_check)

    s = sub.add_parser("session", help="render a scripted session: WebM + Y4M video and per-frame ground truth CSV")
    s.add_argument("--script", type=Path, default=None, help="YAML session script (default: built-in 3x3 calibration, free looking, validation)")
    s.add_argument("--out", type=Path, required=True)
    s.add_argument("--seed", type=int, default=None, help="overrides the script's seed")
    s.add_argument("--no-webm", action="store_true", help="write only the Y4M and the CSV")
    s.add_argument("--reuse", action="store_true",
                   help="keep a session already in --out if it was rendered from the same script by this renderer version")
    s.set_defaults(func=_session)

    d = sub.add_parser("dataset", help="training shards (eye patches via the geometry core, exactly as inference)")
    d.add_argument("--n", type=int, required=True, help="number of renders to attempt")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--out", type=Path, required=True)
    d.add_argument("--workers", type=int, default=1)
    d.add_argument("--subjects", type=int, default=60)
    d.add_argument("--identities", default=None,
                   help="comma-separated identities the subjects cycle through (default: the two photos); "
                        "painted<K> is a painted face (training/synth/painted.py), painted<A>-<B> a range of them")
    d.add_argument("--first-variation", type=int, default=0,
                   help="the subjects' first variation index (default 0). Variation 0 of an identity is the "
                        "identity as it is: the default eyes (kappa, eyeball, iris size and colour) and no glasses. "
                        "With one subject per painted identity, pass 1 so that every subject's eyes and glasses are sampled")
    d.add_argument("--shard-size", type=int, default=1000)
    d.add_argument("--poses-per-group", type=int, default=10, help="frames per still head pose (pose_group)")
    d.add_argument("--head-pose-method", choices=["paper", "perspective"], default=None,
                   help="FrameGeometry's head-pose method for the model inputs (default: constants.HEAD_POSE_METHOD); "
                        "recorded in the manifest and, after training, in the model card")
    d.set_defaults(func=_dataset)


def _camera_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    from webeyetrack.cli import add_deprecated_alias

    p.add_argument("--focal-px", type=float, default=None, help="focal length in px (default: sampled 52-72 deg hfov)")
    add_deprecated_alias(p, "--focal", "--focal-px", "focal_px", type=float)
    p.add_argument("--degradation", type=float, default=1.0, help="webcam degradation strength (0 = clean)")


def _positive(args, *names) -> None:
    from webeyetrack.cli import CLIError

    for n in names:
        if getattr(args, n) is not None and getattr(args, n) <= 0:
            raise CLIError(f"--{n.replace('_', '-')} must be positive")


def _frames(args) -> int:
    from .frames import write_frames

    _positive(args, "n", "width", "height", "focal_px", "subjects")
    path = write_frames(args.out, args.n, args.seed, n_subjects=args.subjects, width=args.width,
                        height=args.height, focal_px=args.focal_px, degradation=args.degradation,
                        blink_prob=args.blink_prob)
    print(f"wrote {args.n} frames and {path}")
    return 0


def _check(args) -> int:
    from .check import run_check

    _positive(args, "n", "sheet_subjects", "speed_frames")
    run_check(args.out, n=args.n, seed=args.seed, sheet_subjects=args.sheet_subjects, speed_frames=args.speed_frames)
    return 0


def _session(args) -> int:
    from webeyetrack.cli import CLIError

    from .session import SessionScriptError, render_session

    try:
        render_session(args.script, args.out, seed=args.seed, webm=not args.no_webm, reuse=args.reuse)
    except (SessionScriptError, FileNotFoundError) as exc:
        raise CLIError(str(exc)) from exc
    return 0


def _dataset(args) -> int:
    from webeyetrack.cli import CLIError

    from .dataset import write_dataset
    from .identity import IdentityError, parse_identities

    _positive(args, "n", "workers", "subjects", "shard_size", "poses_per_group")
    if args.first_variation < 0:
        raise CLIError(f"--first-variation must be >= 0, got {args.first_variation}")
    try:
        identities = parse_identities(args.identities) if args.identities else None
    except IdentityError as exc:
        raise CLIError(str(exc)) from exc
    write_dataset(args.out, n=args.n, seed=args.seed, workers=args.workers, n_subjects=args.subjects,
                  shard_size=args.shard_size, poses_per_group=args.poses_per_group,
                  head_pose_method=args.head_pose_method, identities=identities, first_variation=args.first_variation)
    return 0
