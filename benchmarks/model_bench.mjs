// TF.js latency of an exported BlazeGaze in Node, per backend (cpu, wasm).
//   node benchmarks/model_bench.mjs DIR [iterations]
// DIR holds model.json (+ encoder/, head/). Prints one JSON object: per backend, median ms of
// full-model predict at batch 1, encoder predict of 9 frames, and one head-only SGD step / the
// card's whole adaptation (steps from DIR/model_card.json, else 5) on 9 cached embeddings.
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import * as tf from '@tensorflow/tfjs';
import { setWasmPaths } from '@tensorflow/tfjs-backend-wasm';

const dir = path.resolve(process.argv[2] ?? 'models_tfjs/blazegaze');
const iters = Number(process.argv[3] ?? 30);
const require = createRequire(import.meta.url);
setWasmPaths(path.dirname(require.resolve('@tensorflow/tfjs-backend-wasm/dist/tfjs-backend-wasm.wasm')) + path.sep);

async function load(d) {
  const json = JSON.parse(fs.readFileSync(path.join(d, 'model.json'), 'utf8'));
  const specs = [];
  const bufs = [];
  for (const g of json.weightsManifest) {
    specs.push(...g.weights);
    for (const p of g.paths) bufs.push(fs.readFileSync(path.join(d, p)));
  }
  const all = Buffer.concat(bufs);
  return tf.loadLayersModel(tf.io.fromMemory({
    modelTopology: json.modelTopology, weightSpecs: specs,
    weightData: all.buffer.slice(all.byteOffset, all.byteOffset + all.byteLength),
  }));
}

async function timeit(fn, n) {
  for (let i = 0; i < 3; i++) await fn();
  const t = [];
  for (let i = 0; i < n; i++) {
    const t0 = performance.now();
    await fn();
    t.push(performance.now() - t0);
  }
  t.sort((a, b) => a - b);
  return t[Math.floor(t.length / 2)];
}

let steps = 5;
let lr = 1e-2;
const cardPath = path.join(dir, 'model_card.json');
if (fs.existsSync(cardPath)) {
  const card = JSON.parse(fs.readFileSync(cardPath, 'utf8'));
  steps = card.adaptation.steps;
  lr = card.adaptation.learning_rate;
}
const out = { dir, iterations: iters, adaptation_steps: steps };
for (const backend of ['wasm', 'cpu']) {
  await tf.setBackend(backend);
  await tf.ready();
  const full = await load(dir);
  const enc = await load(path.join(dir, 'encoder'));
  const head = await load(path.join(dir, 'head'));
  const [, h, w, c] = full.inputs[0].shape;
  const x1 = tf.randomUniform([1, h, w, c]);
  const p1 = tf.randomNormal([1, 12]);
  const x9 = tf.randomUniform([9, h, w, c]);
  const n = backend === 'cpu' ? Math.max(3, Math.floor(iters / 10)) : iters;
  const predict = await timeit(async () => { const y = full.predict([x1, p1]); await y.data(); y.dispose(); }, n);
  const encode9 = await timeit(async () => { const y = enc.predict(x9); await y.data(); y.dispose(); }, Math.max(3, Math.floor(n / 3)));
  const emb = enc.predict(x9);
  const p9 = tf.randomNormal([9, 12]);
  const g9 = tf.randomUniform([9, 2], -0.4, 0.4);
  const opt = tf.train.sgd(lr);
  const vars = head.trainableWeights.map((v) => v.read());
  const loss = () => tf.tidy(() => tf.mean(tf.sum(tf.square(tf.sub(head.apply([emb, p9], { training: true }), g9)), -1)));
  const step = await timeit(async () => { opt.minimize(loss, false, vars); await vars[0].data(); }, iters);
  const adapt = await timeit(async () => { for (let i = 0; i < steps; i++) opt.minimize(loss, false, vars); await vars[0].data(); }, Math.max(3, Math.floor(iters / 3)));
  out[backend] = { predict_ms: predict, encode9_ms: encode9, head_step_ms: step, adaptation_ms: adapt,
    calibration_total_ms: encode9 + adapt };
  tf.dispose([x1, p1, x9, emb, p9, g9]);
  full.dispose(); enc.dispose(); head.dispose();
}
console.log(JSON.stringify(out));
