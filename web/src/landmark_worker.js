// Web Worker entry of the CPU landmark path (web/src/landmarks/cpu_landmarker.js): MediaPipe's face
// mesh pipeline on wasm (the detector on TF.js, the mesh on onnxruntime-web or TF.js), off the main
// thread, on the one RPC protocol (rpc.js).
//
//   init {modelBase, wasmBase, ortBase?, meshRuntime?, meshThreads?, backend?, staticImageMode?}
//        -> {backend, threads, simd, meshRuntime, meshRuntimeReason, meshThreads, meshThreadsReason, isolated}
//   detect {bitmap, t}   -> {result: LandmarkResult + {detected, presence, timings}, pixels: {data, width, height}}
//       the bitmap is drawn once; its RGBA pixels come back (transferred) so that the tracker
//       worker gets the frame without a second readback
//   reset  forget the tracked face | memory -> tf.memory() | dispose

import * as tf from '@tensorflow/tfjs';
import { createCpuFaceLandmarker } from './landmarks/cpu_landmarker.js';
import { serveRpc, withTransfer } from './rpc.js';
import { startTfjsBackend } from './tfjs_backend.js';

/** @type {import('./landmarks/cpu_landmarker.js').CpuFaceLandmarker | null} */
let landmarker = null;
/** @type {OffscreenCanvas | null} */
let canvas = null;
/** @type {OffscreenCanvasRenderingContext2D | null} */
let ctx = null;

function need() {
  if (!landmarker) throw new Error('landmark worker: send init first');
  return landmarker;
}

/** RGBA pixels of an ImageBitmap (drawn on a reused OffscreenCanvas); the bitmap is closed. */
function pixels(bitmap) {
  if (!canvas || canvas.width !== bitmap.width || canvas.height !== bitmap.height) {
    canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    ctx = canvas.getContext('2d', { willReadFrequently: true });
  }
  const c = /** @type {OffscreenCanvasRenderingContext2D} */ (ctx);
  c.drawImage(bitmap, 0, 0);
  bitmap.close();
  const img = c.getImageData(0, 0, canvas.width, canvas.height);
  return { data: img.data, width: img.width, height: img.height, channels: 4 };
}

serveRpc(self, {
  async init(m) {
    const backend = m.backend ?? 'wasm';
    await startTfjsBackend(tf, backend, m.wasmBase);
    landmarker = await createCpuFaceLandmarker({
      tf, modelBase: m.modelBase, staticImageMode: Boolean(m.staticImageMode),
      meshRuntime: m.meshRuntime ?? 'auto', meshThreads: m.meshThreads ?? 'auto', ...(m.ortBase ? { ortBase: m.ortBase } : {}),
    });
    const wasm = /** @type {any} */ (tf.backend());
    return {
      backend: tf.getBackend(),
      threads: typeof wasm?.getThreadsCount === 'function' ? wasm.getThreadsCount() : 1,
      simd: Boolean(await tf.env().getAsync('WASM_HAS_SIMD_SUPPORT').catch(() => false)),
      meshRuntime: landmarker.meshRuntime,
      meshRuntimeReason: landmarker.meshRuntimeReason,
      meshThreads: landmarker.meshThreads,
      meshThreadsReason: landmarker.meshThreadsReason,
      isolated: Boolean(self.crossOriginIsolated),
    };
  },
  async detect(m) {
    const lm = need();
    const t0 = performance.now();
    const image = pixels(m.bitmap);
    const readMs = performance.now() - t0;
    const r = await lm.detect(image);
    const result = {
      facePresent: r.facePresent, landmarksPx: r.landmarksPx, numFaces: r.numFaces, width: r.width, height: r.height,
      detected: r.detected, presence: r.presence, timings: { ...r.timings, readMs },
    };
    const transfer = [image.data.buffer];
    if (r.landmarksPx) transfer.push(r.landmarksPx.buffer);
    return withTransfer({ result, pixels: { data: image.data, width: image.width, height: image.height } }, transfer);
  },
  reset: () => need().reset(),
  memory: () => ({ ...tf.memory(), jsHeapBytes: /** @type {any} */ (performance).memory?.usedJSHeapSize ?? null }),
  dispose() {
    landmarker?.close();
    landmarker = null;
    return { numTensors: tf.memory().numTensors };
  },
});
