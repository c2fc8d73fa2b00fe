"""Measure a model's mean response on unseen faces and write its inverse (the response map):
the same as ``webeyetrack response-map`` (training/blazegaze/response_map.py documents it).

    .venv/bin/python benchmarks/response_map.py --model models_tfjs/blazegaze [--frames 6000] [--write-card]
"""

from __future__ import annotations

import argparse


def main() -> int:
    from webeyetrack.training.blazegaze.response_map import add_arguments, run

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap)
    return run(ap.parse_args())


if __name__ == "__main__":
    raise SystemExit(main())
