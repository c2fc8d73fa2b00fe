// The landmark stage (tracker/landmark_stage.js) of the CPU landmark path: landmarks in their own
// Web Worker (landmark_worker.js), so that in the frame loop they run beside the tracker worker
// (geometry, BlazeGaze) instead of on the page's main thread. The frame's bitmap is transferred
// to the worker, which reads its pixels once and sends them back with the landmarks, for the
// tracker worker.

import { openModuleWorker } from '../assets.js';
import { createRpc } from '../rpc.js';

/**
 * @typedef {Object} WorkerStageOptions
 * @property {string} landmarkWorkerUrl  the bundled landmark worker
 * @property {string} landmarkModelBase  URL prefix of the detector and mesh graph models
 * @property {string} tfjsWasmBase  TF.js wasm binaries
 * @property {string} [ortBase]  onnxruntime-web's files (the mesh's runtime)
 * @property {'auto' | 'onnx' | 'tfjs'} [meshRuntime='auto']
 * @property {'auto' | number} [meshThreads='auto']  onnxruntime-web threads of the mesh (cross-origin isolated pages)
 */

/**
 * Start the landmark worker and load its models.
 * @param {WorkerStageOptions} opts
 * @returns {Promise<import('../tracker/landmark_stage.js').LandmarkStage>}
 */
export async function createWorkerLandmarkStage(opts) {
  const worker = openModuleWorker(opts.landmarkWorkerUrl, 'webeyetrack-landmarks');
  const rpc = createRpc(worker, { name: 'landmark' });
  let info;
  try {
    info = await rpc.call('init', {
      modelBase: opts.landmarkModelBase, wasmBase: opts.tfjsWasmBase, backend: 'wasm',
      ortBase: opts.ortBase, meshRuntime: opts.meshRuntime ?? 'auto', meshThreads: opts.meshThreads ?? 'auto',
    });
  } catch (err) {
    rpc.close();
    throw new Error(`CPU landmarks could not start: ${err?.message ?? err}`, { cause: err });
  }
  return {
    where: 'worker',
    backend: 'cpu',
    info,
    async detect(bitmap, tMs) {
      const t0 = performance.now();
      const { result, pixels } = await rpc.call('detect', { bitmap, t: tMs }, [bitmap]);
      return { result, bitmap: null, pixels, ms: performance.now() - t0 };
    },
    reset: () => rpc.call('reset'),
    memory: () => rpc.call('memory'),
    close: () => rpc.close(),
  };
}
