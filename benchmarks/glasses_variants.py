"""One session of calibration_correction.py's faces with glasses, rendered again with one thing
changed, to tell what about glasses breaks the gaze after the head moves (issue #13; figures in
docs/training/painted480v/README.md).

    .venv/bin/python benchmarks/glasses_variants.py --model data/models/dec25 --session 1 \
        --variant bare|flat|oracle-scale [--variant ...]

Variants (the session's script, screen and head path unchanged):

* ``as-is``: the benchmark's own render (build/bench/correction/);
* ``bare``: the same face without glasses;
* ``flat``: the rims moved back onto the iris plane, so that they do not slide across the eye when the
  head turns (no parallax);
* ``faint``: the rims (and bridge and temples) at 30 % opacity, low contrast like a photo's own glasses;
* ``no-temples``: rims and bridge only, no temple arms (which enter the eye patch when the head turns);
* ``oracle-scale``: the benchmark's render, with the tracker's face scale fixed to the subject's true
  face width (no distance bias from the iris).

Prints the accuracy (cm) of the head-still and head-moved validation dots and of the calibration
dots, without correction and with the card's (gain ridge 0.003, embedding ridge 8 with the card's
floor). Renders go to build/bench/glasses/ (about a minute each).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import calibration_correction as cc  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = ("as-is", "bare", "flat", "faint", "no-temples", "oracle-scale")


def render_variant(variant: str, script: dict, out: Path) -> Path:
    """Render the session with ``variant``'s change into ``out`` (kept when rendered from the same
    script by the same renderer version: ``render_session``'s ``reuse``)."""
    import webeyetrack.training.synth.render as render_mod
    import webeyetrack.training.synth.session as session_mod
    from webeyetrack.training.synth.identity import parse_subject

    parse, draw, stroke = session_mod.parse_subject, render_mod._draw_glasses, render_mod._stroke
    try:
        if variant == "bare":
            def bare(name, seed=0):
                s = parse_subject(name, seed)
                return replace(s, variation=replace(s.variation, glasses=None))
            session_mod.parse_subject = bare
        elif variant == "flat":
            # _draw_glasses puts the rims at (eye centre - radius - 0.9 cm) in depth; shifting the
            # centre it sees by 0.9 cm + 0.1 radius puts them at 0.9 radius in front of the centre,
            # about the iris plane
            def flat(img, subject, intr, R, t):
                eyes = {k: replace(e, center=np.asarray(e.center) + [0.0, 0.0, 0.9 + 0.1 * e.radius])
                        for k, e in subject.eyes.items()}
                draw(img, replace(subject, eyes=eyes), intr, R, t)
            render_mod._draw_glasses = flat
        elif variant == "faint":
            def faint(img, lines, rgb, width_px):
                inked = img.copy()
                stroke(inked, lines, rgb, width_px)
                img[:] = np.round(0.7 * img + 0.3 * inked).astype(np.uint8)
            render_mod._stroke = faint
        elif variant == "no-temples":
            def rims_only(img, lines, rgb, width_px):
                stroke(img, lines[:3], rgb, width_px)  # _draw_glasses: two rims, the bridge, then temples
            render_mod._stroke = rims_only
        out.parent.mkdir(parents=True, exist_ok=True)
        spec = out.parent / f"{out.name}.json"
        spec.write_text(json.dumps(script))
        session_mod.render_session(spec, out, progress=False, reuse=True)
    finally:
        session_mod.parse_subject, render_mod._draw_glasses, render_mod._stroke = parse, draw, stroke
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=str(ROOT / "models_tfjs" / "blazegaze"))
    ap.add_argument("--session", type=int, default=1, help="calibration_correction.py --painted session index")
    ap.add_argument("--variant", action="append", choices=VARIANTS, help="repeatable (default: all)")
    a = ap.parse_args()

    from webeyetrack.training.synth.identity import parse_subject

    label, script = cc.session_script(a.session, "cycle", True)
    subject = parse_subject(script["subject"])
    if not subject.variation.glasses:
        print(f"note: {script['subject']} wears no glasses", file=sys.stderr)
    floor = cc.card_floor(a.model)
    for variant in a.variant or VARIANTS:
        base = ROOT / "build" / "bench" / "correction" / f"{a.session}-{script['subject']}"
        if variant in ("as-is", "oracle-scale"):
            d = cc.render(script, base)
        else:
            d = render_variant(variant, script, ROOT / "build" / "bench" / "glasses" / f"{a.session}-{script['subject']}-{variant}")
        configure = None
        if variant == "oracle-scale":
            class TrueWidth:  # FaceScaleEstimator's interface, answering the subject's true width
                def offer(self, *args, **kwargs):
                    return True

                def value(self):
                    return subject.face_width_cm

            def configure(tracker):
                tracker._configure(script["width"], script["height"])
                tracker.geometry.scale = TrueWidth()
        run = cc.measure_session(a.model, d, script, desc=variant, configure=configure)
        tracker = run["tracker"]
        cells = []
        for name, ridges in (("none", None), ("card", (0.003, 0.0, 8.0))):
            tracker.model.correction_options = cc.correction_options(ridges, floor)
            tracker.personalise(run["ms"][-1].t)
            still, moved, calib = cc.score(tracker, run["ms"], run["val"], run["phases"], run["size"], run["cal"])
            cells.append(f"{name}: still {still:.2f} moved {moved:.2f} calibration {calib:.2f}")
        print(f"{a.session} {script['subject']} {variant:13s} {Path(a.model).name}: " + " | ".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
