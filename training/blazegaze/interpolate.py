"""Weights on the straight line between two BlazeGaze models of one layout.

``(1 - alpha) * a + alpha * b`` for every weight tensor, written as an .h5 that ``stage1.init_weights``
loads. Meant for a fine-tune and the weights it started from (weight-space ensembling, as in
"WiSE-FT", Wortsman et al. 2022): both lie in one basin, so the point between them is a model too.
``a`` and ``b`` may be exported models (``keras/blazegaze.h5``) or stage-1 ``best.h5`` files; a layer
that only one of them holds (the reconstruction decoder is not exported) is refused unless
``--allow-missing`` names it, in which case that layer is taken from the file that has it.

    python -m webeyetrack.training.blazegaze.interpolate --config CFG --a A.h5 --b B.h5 --alpha 0.5 --out MID.h5
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from .config import load_config
from .model import build_models


def _layer_weights(models, path: Path) -> dict[str, list[np.ndarray]]:
    """Each weighted layer of ``models.train`` as loaded from ``path`` (by name); layers the file
    does not hold come back unchanged, so a sentinel tells them apart."""
    sentinel = 1.2345e-3
    for layer in models.train.layers:
        if layer.weights:
            layer.set_weights([np.full(w.shape, sentinel, w.dtype) for w in layer.get_weights()])
    models.train.load_weights(str(path), by_name=True, skip_mismatch=False)
    out = {}
    for layer in models.train.layers:
        ws = layer.get_weights()
        if ws and not all(np.all(w == np.asarray(sentinel, w.dtype)) for w in ws):
            out[layer.name] = ws
    return out


def interpolate(model_cfg, a: str, b: str, alpha: float, out: str, allow_missing: tuple[str, ...] = ()) -> dict:
    """Write the interpolated weights of two .h5 files of the layout ``model_cfg`` (a ModelConfig)."""
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"--alpha must be in [0, 1], got {alpha}")
    for p in (a, b):
        if not Path(p).is_file():
            raise FileNotFoundError(f"{p} is not a file (an .h5 of a BlazeGaze model)")
    models = build_models(model_cfg)
    wa = _layer_weights(models, Path(a))
    wb = _layer_weights(models, Path(b))
    only = sorted(set(wa) ^ set(wb))
    refused = [n for n in only if not any(n.startswith(m) for m in allow_missing)]
    if refused:
        raise ValueError(f"layers held by only one of the two files: {refused} (--allow-missing PREFIX to take them "
                         "from the file that has them)")
    mixed, taken = 0, 0
    for layer in models.train.layers:
        if layer.name in wa and layer.name in wb:
            layer.set_weights([(1.0 - alpha) * x + alpha * y for x, y in zip(wa[layer.name], wb[layer.name], strict=True)])
            mixed += 1
        elif layer.name in wa or layer.name in wb:
            layer.set_weights(wa.get(layer.name) or wb[layer.name])
            taken += 1
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    models.train.save_weights(out)
    dist = float(np.sqrt(sum(float(np.sum((x - y) ** 2)) for n in set(wa) & set(wb)
                             for x, y in zip(wa[n], wb[n], strict=True))))
    info = {"mixed_layers": mixed, "taken_layers": taken, "alpha": alpha, "l2_distance_a_b": dist, "out": out}
    print(f"interpolate: {mixed} layers mixed at alpha {alpha}, {taken} taken from the one file holding them; "
          f"|a - b| = {dist:.4f}; wrote {out}")
    return info


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True, help="a training config of the models' layout")
    ap.add_argument("--a", required=True)
    ap.add_argument("--b", required=True)
    ap.add_argument("--alpha", type=float, default=0.5, help="weight of b")
    ap.add_argument("--out", required=True)
    ap.add_argument("--allow-missing", action="append", default=[], help="layer-name prefix that only one file may hold")
    args = ap.parse_args(argv)
    interpolate(load_config(args.config).model, args.a, args.b, args.alpha, args.out, tuple(args.allow_missing))


if __name__ == "__main__":
    main()
