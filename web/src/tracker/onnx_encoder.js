// The BlazeGaze encoder on onnxruntime-web (wasm, SIMD, threads when cross-origin isolated): the
// alternative to the TF.js encoder for GazeModel. The ONNX file is written at export time from the
// same Keras encoder (training/blazegaze/onnx_export.py, model card `files.encoder_onnx`); it takes
// the patch as [1, 3, H, W] float32 (planes, uint8 / 255) and answers the same embedding as
// encoder/model.json (max |difference| about 1e-7, web/test/unit/onnx_encoder_parity.test.js).
//
// Measured on 2 shared cores in headless Chromium (benchmarks/blazegaze_runtime_browser.mjs): one
// thread is as fast as TF.js wasm (about 10.5 ms); a second thread only pays where a core is free
// (min 7.3 ms, median 21.6 ms when the other core is busy). So `auto` picks this path only with
// threads that have cores of their own: a cross-origin isolated context (SharedArrayBuffer) and at
// least 6 logical cores (the page's main thread and the landmark mesh's two threads keep about 3).
// Without isolation onnxruntime-web runs one thread (it cannot start wasm threads).

/** Default URL of onnxruntime-web's wasm ES module, served from node_modules by our server. */
export const DEFAULT_ORT_BASE = '/vendor/onnxruntime-web/';
const ORT_MODULE = 'ort.wasm.min.mjs';

/**
 * Which encoder runtime to use.
 * @param {{requested?: string, hasOnnxModel: boolean, crossOriginIsolated?: boolean, hardwareConcurrency?: number}} o
 * @returns {{runtime: 'tfjs' | 'onnx', threads: number, reason: string}}
 */
export function chooseEncoderRuntime({ requested = 'auto', hasOnnxModel, crossOriginIsolated = false, hardwareConcurrency = 1 }) {
  const cores = Math.max(1, Math.floor(Number(hardwareConcurrency) || 1));
  const threadsPossible = Boolean(crossOriginIsolated);
  // what the page's main thread and the landmark mesh (two threads from 4 cores) leave, at most 4
  const threads = threadsPossible ? Math.max(1, Math.min(4, Math.floor((cores - 2) / 2))) : 1;
  if (requested === 'tfjs') return { runtime: 'tfjs', threads: 1, reason: 'requested' };
  if (requested === 'onnx') {
    if (!hasOnnxModel) throw new Error('encoderRuntime "onnx": the model card names no ONNX encoder (files.encoder_onnx); re-export the model');
    return { runtime: 'onnx', threads, reason: threadsPossible ? 'requested' : 'requested (not cross-origin isolated: 1 thread)' };
  }
  if (requested !== 'auto') throw new Error(`encoderRuntime must be "auto", "tfjs" or "onnx", not ${JSON.stringify(requested)}`);
  if (!hasOnnxModel) return { runtime: 'tfjs', threads: 1, reason: 'auto: no ONNX encoder in the model card' };
  if (!threadsPossible) return { runtime: 'tfjs', threads: 1, reason: 'auto: not cross-origin isolated, so no wasm threads (one onnxruntime thread is no faster than TF.js)' };
  if (threads < 2) return { runtime: 'tfjs', threads: 1, reason: `auto: ${cores} logical cores leave no core for a second encoder thread` };
  return { runtime: 'onnx', threads, reason: `auto: cross-origin isolated, ${cores} logical cores` };
}

/** Load onnxruntime-web's wasm build from `base` (a URL directory ending in '/'). */
export async function importOrt(base = DEFAULT_ORT_BASE) {
  const b = base.endsWith('/') ? base : `${base}/`;
  const url = new URL(`${b}${ORT_MODULE}`, globalThis.location?.href).href;
  const ort = await import(/* webpackIgnore: true */ url);
  ort.env.wasm.wasmPaths = new URL(b, globalThis.location?.href).href;
  return ort;
}

export class OnnxEncoder {
  /**
   * @param {any} ort  the onnxruntime-web module
   * @param {any} session  ort.InferenceSession
   * @param {number[]} patchShape  [H, W, C]
   * @param {number} threads
   */
  constructor(ort, session, patchShape, threads) {
    this.ort = ort;
    this.session = session;
    this.patchShape = patchShape;
    this.threads = threads;
    const [h, w, c] = patchShape;
    this.inputName = session.inputNames[0];
    this.outputName = session.outputNames[0];
    /** reused input planes */
    this.planes = new Float32Array(h * w * c);
  }

  /**
   * @param {any} ort  onnxruntime-web (its env.wasm.wasmPaths set where needed)
   * @param {Uint8Array | ArrayBuffer | string} model  the ONNX bytes or a URL
   * @param {{patchShape: number[], threads?: number}} o
   */
  static async create(ort, model, { patchShape, threads = 1 }) {
    // numThreads is process-wide in onnxruntime-web and read when its wasm starts (first session)
    ort.env.wasm.numThreads = threads;
    ort.env.wasm.proxy = false;
    const bytes = model instanceof ArrayBuffer ? new Uint8Array(model) : model;
    const session = await ort.InferenceSession.create(bytes, {
      executionProviders: ['wasm'],
      graphOptimizationLevel: 'all',
      // no busy-waiting between frames: the landmark stage needs those cycles
      extra: { session: { intra_op: { allow_spinning: '0' } } },
    });
    const [h, w, c] = patchShape;
    const dims = session.inputMetadata?.[0]?.shape;
    if (Array.isArray(dims) && dims.join(',') !== [1, c, h, w].join(',')) {
      await session.release();
      throw new Error(`ONNX encoder input is [${dims}], expected [1, ${c}, ${h}, ${w}]`);
    }
    return new OnnxEncoder(ort, session, patchShape, ort.env.wasm.numThreads);
  }

  /**
   * Embedding of one eye patch (same answer as the TF.js encoder).
   * @param {Uint8Array | Uint8ClampedArray} patch  H x W x 3 RGB uint8
   * @returns {Promise<Float32Array>}
   */
  async embed(patch) {
    const [h, w, c] = this.patchShape;
    const plane = h * w;
    if (patch.length !== plane * c) throw new RangeError(`eye patch has ${patch.length} values, expected ${plane * c}`);
    const f = this.planes;
    for (let i = 0, j = 0; i < plane; i++, j += c) {
      for (let k = 0; k < c; k++) f[k * plane + i] = patch[j + k] / 255;
    }
    const input = new this.ort.Tensor('float32', f, [1, c, h, w]);
    const out = await this.session.run({ [this.inputName]: input });
    const t = out[this.outputName];
    const data = Float32Array.from(t.data);
    t.dispose?.();
    return data;
  }

  async dispose() {
    await this.session.release();
  }
}
