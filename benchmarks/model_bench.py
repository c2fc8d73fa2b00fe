"""BlazeGaze size and speed: parameters, FLOPs, weight bytes, Python and TF.js latency, adaptation time.

    .venv/bin/python benchmarks/model_bench.py [--config FILE] [--model-dir models_tfjs/blazegaze]

Uses the exported model in ``--model-dir`` if it has a model.json (and its architecture from
model_card.json), otherwise the architecture of ``--config`` (default config) with random weights
(latency does not depend on the weight values), exported to a temporary directory for TF.js.
Prints a table beside the paper's figures (0.16 M params, 0.15 GFLOPs, 0.88 ms on an i7-11700F).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PAPER = {"params_M": 0.16, "GFLOPs": 0.15, "latency_ms": 0.88}


def count_flops(model, shapes) -> int:
    """Floating-point operations of one forward pass (TF profiler on the frozen graph)."""
    from webeyetrack.training.blazegaze import keras_modules

    tf, _ = keras_modules()
    from tensorflow.python.framework.convert_to_constants import convert_variables_to_constants_v2

    specs = [tf.TensorSpec([1, *s], tf.float32) for s in shapes]
    fn = tf.function(lambda *xs: model(list(xs) if len(xs) > 1 else xs[0], training=False))
    frozen = convert_variables_to_constants_v2(fn.get_concrete_function(*specs))
    opts = tf.compat.v1.profiler.ProfileOptionBuilder.float_operation()
    opts["output"] = "none"
    info = tf.compat.v1.profiler.profile(graph=frozen.graph, run_meta=tf.compat.v1.RunMetadata(), cmd="op",
                                         options=opts)
    return int(info.total_float_ops)


def median_ms(fn, n: int) -> float:
    for _ in range(5):
        fn()
    t = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        t.append((time.perf_counter() - t0) * 1000)
    return float(np.median(t))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config")
    ap.add_argument("--model-dir", default=str(ROOT / "models_tfjs" / "blazegaze"))
    ap.add_argument("--iterations", type=int, default=50)
    args = ap.parse_args(argv)

    from webeyetrack.training.blazegaze import keras_modules
    from webeyetrack.training.blazegaze.config import ModelConfig, load_config
    from webeyetrack.training.blazegaze.export import save_tfjs
    from webeyetrack.training.blazegaze.maml import HeadMAML
    from webeyetrack.training.blazegaze.model import build_models

    tf, _ = keras_modules()
    cfg = load_config(args.config)
    mdir = Path(args.model_dir)
    trained = (mdir / "model.json").exists() and (mdir / "model_card.json").exists()
    if trained:
        card = json.loads((mdir / "model_card.json").read_text())
        cfg.model = ModelConfig(**card["architecture"])
        steps, lr = card["adaptation"]["steps"], card["adaptation"]["learning_rate"]
    else:
        steps, lr = cfg.maml.inner_steps, cfg.maml.inner_lr
    models = build_models(cfg.model)
    if trained:
        models.full.load_weights(str(mdir / "keras" / "blazegaze.h5"))
    H, W = cfg.model.patch_height, cfg.model.patch_width
    params = models.inference_param_count()
    flops = count_flops(models.full, [(H, W, 3), (12,)])

    x = tf.random.uniform([1, H, W, 3])
    p = tf.random.normal([1, 12])
    fn = tf.function(lambda a, b: models.full([a, b], training=False))
    py_ms = median_ms(lambda: fn(x, p).numpy(), args.iterations)
    eager_ms = median_ms(lambda: models.full([x, p], training=False).numpy(), max(5, args.iterations // 5))

    maml = HeadMAML(models, cfg)
    feats = np.random.default_rng(0).normal(size=(9, models.embedding_dim + 12)).astype(np.float32)
    tg = np.random.default_rng(1).uniform(-0.4, 0.4, (9, 2)).astype(np.float32)
    adapt_ms = median_ms(lambda: maml.adapt_weights(feats, tg, lr, steps), args.iterations)
    enc = tf.function(lambda a: models.encoder(a, training=False))
    x9 = tf.random.uniform([9, H, W, 3])
    enc9_ms = median_ms(lambda: enc(x9).numpy(), max(5, args.iterations // 5))

    with tempfile.TemporaryDirectory() as tmp:
        jdir = mdir
        if not trained:
            jdir = Path(tmp)
            save_tfjs(models.full, jdir)
            save_tfjs(models.encoder, jdir / "encoder")
            save_tfjs(models.head, jdir / "head")
        weight_bytes = sum(f.stat().st_size for f in jdir.glob("*.bin"))
        enc_head_bytes = sum(f.stat().st_size for d in ("encoder", "head") for f in (jdir / d).glob("*.bin"))
        r = subprocess.run(["node", str(ROOT / "benchmarks" / "model_bench.mjs"), str(jdir), str(args.iterations)],
                           capture_output=True, text=True, cwd=ROOT)
        if r.returncode != 0:
            print(r.stderr, file=sys.stderr)
            return 1
        js = json.loads(r.stdout.strip().splitlines()[-1])

    rows = [
        ("model", "trained export" if trained else "random weights (architecture only)", ""),
        ("params encoder+head (M)", f"{params / 1e6:.4f}", PAPER["params_M"]),
        ("params incl. decoder (M)", f"{models.train.count_params() / 1e6:.4f}", ""),
        ("GFLOPs (full model, batch 1)", f"{flops / 1e9:.3f}", PAPER["GFLOPs"]),
        ("weight bytes float32 (full model .bin)", f"{weight_bytes}", "~670 KB"),
        ("weight bytes encoder+head .bin", f"{enc_head_bytes}", ""),
        ("Python latency batch 1, tf.function (ms)", f"{py_ms:.2f}", PAPER["latency_ms"]),
        ("Python latency batch 1, eager (ms)", f"{eager_ms:.2f}", ""),
        ("Python encoder, 9 frames (ms)", f"{enc9_ms:.2f}", ""),
        (f"Python adaptation, 9 samples x {steps} steps (ms)", f"{adapt_ms:.2f}", ""),
    ]
    for b in ("wasm", "cpu"):
        j = js[b]
        rows += [
            (f"TF.js {b}: predict batch 1 (ms)", f"{j['predict_ms']:.2f}", ""),
            (f"TF.js {b}: encoder 9 frames (ms)", f"{j['encode9_ms']:.2f}", ""),
            (f"TF.js {b}: one head SGD step, 9 cached embeddings (ms)", f"{j['head_step_ms']:.2f}", ""),
            (f"TF.js {b}: adaptation {js['adaptation_steps']} steps (ms)", f"{j['adaptation_ms']:.2f}", ""),
        ]
    w = max(len(r[0]) for r in rows)
    print(f"{'metric':<{w}}  {'measured':>34}  paper")
    for name, val, paper in rows:
        print(f"{name:<{w}}  {val:>34}  {paper}")
    print("(machine: this host; paper: i7-11700F desktop CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
