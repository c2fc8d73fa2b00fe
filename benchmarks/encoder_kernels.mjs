// Where the BlazeGaze encoder's time goes: the fused TF.js plan (web/src/tracker/fused_encoder.js,
// what GazeModel.embed runs) on the wasm backend in Node, one thread, per kernel and output shape,
// from tf.profile over several calls. Prints the wall time per call and the kernels that take it.
//
//   node benchmarks/encoder_kernels.mjs [--model models_tfjs/blazegaze] [--calls 20]
//
// Node, not the browser: the kernels are the same wasm; the shares are what matter (compare the
// browser's totals with benchmarks/blazegaze_runtime_browser.mjs).

import path from 'node:path';
import { parseArgs } from 'node:util';

import * as tf from '@tensorflow/tfjs';
import '@tensorflow/tfjs-backend-wasm';

import { fusedEncoder } from '../web/src/tracker/fused_encoder.js';
import { diskModelHandler } from '../web/test/unit/golden.js';

const { values: args } = parseArgs({
  options: {
    model: { type: 'string', default: path.join(path.dirname(new URL(import.meta.url).pathname), '..', 'models_tfjs', 'blazegaze') },
    calls: { type: 'string', default: '20' },
  },
});
const CALLS = Number(args.calls);
if (!(CALLS >= 1)) throw new Error('--calls must be >= 1');

await tf.setBackend('wasm');
const encoder = await tf.loadLayersModel(diskModelHandler(tf, path.join(args.model, 'encoder'), 'model.json'));
const plan = fusedEncoder(tf, encoder);
if (!plan.predict) throw new Error(`the encoder cannot be planned: ${plan.reason}`);
const [, h, w, c] = encoder.inputs[0].shape;
const x = tf.randomUniform([1, h, w, c]);
const run = () => tf.tidy(() => plan.predict(x).dataSync());
for (let i = 0; i < 20; i++) run();
const wall = [];
for (let i = 0; i < 100; i++) {
  const t = performance.now();
  run();
  wall.push(performance.now() - t);
}
wall.sort((a, b) => a - b);

const perKernel = new Map();
for (let r = 0; r < CALLS; r++) {
  const p = await tf.profile(run);
  // tf.profile lists each op twice (the op wrapper "name__op" and its kernel): keep the kernels
  for (const k of p.kernels) {
    if (k.name.endsWith('__op')) continue;
    const key = `${k.name} ${JSON.stringify(k.outputShapes[0])}`;
    perKernel.set(key, (perKernel.get(key) ?? 0) + k.kernelTimeMs / CALLS);
  }
}
const total = [...perKernel.values()].reduce((a, b) => a + b, 0);
console.log(`${args.model}: encoder input ${h} x ${w} x ${c}; wall per call median ${wall[50].toFixed(2)} ms, min ${wall[0].toFixed(2)} ms`);
console.log(`kernels (tf.profile, mean over ${CALLS} calls; one line per kernel and output shape, summed over layers): ${total.toFixed(2)} ms`);
for (const [k, v] of [...perKernel.entries()].sort((a, b) => b[1] - a[1]).slice(0, 15)) {
  console.log(`${v.toFixed(3).padStart(7)} ms ${(100 * v / total).toFixed(1).padStart(5)} %  ${k}`);
}
