// Starting TF.js in our workers (the tracker worker and the landmark worker), one way for both.
//
// On a cross-origin isolated page tfjs-backend-wasm 4.22 loads its threaded binary
// (tfjs-backend-wasm-threaded-simd.wasm, an Emscripten pthread pool). That binary never ran more
// than one thread here (getThreadsCount() === 1 whatever setThreadsCount asked;
// docs/tracker/encoder_runtime.md), and live, on the 2-core machine, the pages it ran on gave
// BlazeGaze 11-14 ms against 5-9 ms on the single-threaded SIMD binary, with the landmark mesh on two
// onnxruntime threads beside it (docs/tracker/realtime.md, twenty-first session). So the wasm
// backend always takes the single-threaded SIMD binary: on an isolated page the threads belong to the
// landmark mesh (onnxruntime-web, meshThreads).

import { setWasmPaths } from '@tensorflow/tfjs-backend-wasm';

/**
 * Select and start a TF.js backend.
 * @param {any} tf  the @tensorflow/tfjs module
 * @param {string} backend  'wasm' | 'cpu' | 'webgl' ...
 * @param {string} [wasmBase]  URL directory of tfjs-backend-wasm's .wasm files (backend 'wasm')
 */
export async function startTfjsBackend(tf, backend, wasmBase) {
  if (backend === 'wasm') {
    tf.env().set('WASM_HAS_MULTITHREAD_SUPPORT', false);
    if (wasmBase) setWasmPaths(wasmBase.endsWith('/') ? wasmBase : `${wasmBase}/`);
  }
  if (!(await tf.setBackend(backend))) throw new Error(`TF.js backend ${backend} did not start`);
  await tf.ready();
}
