// Main-thread handle on the geometry Web Worker (web/src/geometry_worker.js).

/**
 * Start the geometry worker and initialise it.
 * @param {{workerUrl?: string | URL, intrinsics: {fx: number, fy: number, cx: number, cy: number, width: number, height: number},
 *          faceGeometryUrl?: string, earThreshold?: number}} options
 * @returns {Promise<{process: (landmarksPx: Float64Array | null, image?: {data: Uint8Array | Uint8ClampedArray, width: number, height: number, channels?: number} | null, numFaces?: number | null) => Promise<import('./geometry/frame.js').FrameFeatures>, reset: () => void, terminate: () => void}>}
 */
export async function createGeometryWorker(options) {
  const url = options.workerUrl ?? '/static/geometry_worker.js';
  const worker = new Worker(url, { type: 'module' });
  let nextId = 1;
  const pending = new Map();
  let ready;
  const readyPromise = new Promise((resolve, reject) => {
    ready = { resolve, reject };
  });
  worker.onmessage = (ev) => {
    const msg = ev.data;
    if (msg.type === 'ready') ready.resolve();
    else if (msg.type === 'result' || msg.type === 'error') {
      const p = pending.get(msg.id);
      if (msg.id === undefined) ready.reject(new Error(msg.message));
      if (!p) return;
      pending.delete(msg.id);
      if (msg.type === 'result') p.resolve(msg.features);
      else p.reject(new Error(msg.message));
    }
  };
  worker.onerror = (ev) => ready.reject(new Error(`geometry worker failed to start: ${ev.message}`));
  worker.postMessage({
    type: 'init',
    intrinsics: options.intrinsics,
    faceGeometryUrl: options.faceGeometryUrl,
    earThreshold: options.earThreshold,
  });
  await readyPromise;
  return {
    process(landmarksPx, image = null, numFaces = null) {
      const id = nextId++;
      return new Promise((resolve, reject) => {
        pending.set(id, { resolve, reject });
        worker.postMessage({ type: 'process', id, landmarksPx, image, numFaces });
      });
    },
    reset() {
      worker.postMessage({ type: 'reset' });
    },
    terminate() {
      worker.terminate();
      for (const p of pending.values()) p.reject(new Error('geometry worker terminated'));
      pending.clear();
    },
  };
}
