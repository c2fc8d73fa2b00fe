// A row-copy GatherV2 for TF.js's wasm backend. The attention mesh samples its eye and lip
// feature maps bilinearly with twelve gathers of 256 rows out of a [2304, 32] map per frame. The
// wasm backend's own Gather kernel (tfjs-backend-wasm 4.22) decomposes every output element's
// index through strides, about 0.4 ms per such gather here; copying whole rows with
// TypedArray.set gives the same bytes in a fraction of that (web/test/unit/landmarks_cpu.test.js
// checks equality; measured in docs/tracker/realtime.md). Only the common case is taken over, a
// gather along axis 0 without batch dimensions of float32 or int32 values; everything else goes
// to the backend's kernel, which stays registered underneath.

const KERNEL = 'GatherV2';
const BACKEND = 'wasm';
const MARK = Symbol.for('webeyetrack.fastGather');

/**
 * Register the row-copy GatherV2 for the wasm backend of `tf` (once; later calls do nothing).
 * @param {any} tf  the caller's TF.js module, with @tensorflow/tfjs-backend-wasm imported
 * @returns {boolean}  whether the row-copy kernel is in place
 */
export function installFastGather(tf) {
  const base = tf.getKernel(KERNEL, BACKEND);
  if (!base) return false;
  if (base.kernelFunc[MARK]) return true;
  const fallback = base.kernelFunc;
  const kernelFunc = (args) => {
    const { inputs, backend, attrs } = args;
    const { x, indices } = inputs;
    const rank = x.shape.length;
    const axis = attrs.axis < 0 ? attrs.axis + rank : attrs.axis;
    if (axis !== 0 || attrs.batchDims || rank < 1 || !(x.dtype === 'float32' || x.dtype === 'int32')) return fallback(args);
    const idx = backend.readSync(indices.dataId);
    const rows = x.shape[0];
    let slice = 1;
    for (let d = 1; d < rank; d++) slice *= x.shape[d];
    for (let i = 0; i < idx.length; i++) {
      const r = idx[i];
      if (!(r >= 0 && r < rows)) throw new RangeError(`GatherV2: the index value ${r} is not in [0, ${rows - 1}]`);
    }
    const out = backend.makeOutput([...indices.shape, ...x.shape.slice(1)], x.dtype);
    // views after makeOutput: allocating may grow (and move) the wasm heap
    const src = backend.typedArrayFromHeap(x);
    const dst = backend.typedArrayFromHeap(out);
    for (let i = 0; i < idx.length; i++) {
      const from = idx[i] * slice;
      dst.set(src.subarray(from, from + slice), i * slice);
    }
    return out;
  };
  kernelFunc[MARK] = true;
  tf.unregisterKernel(KERNEL, BACKEND);
  tf.registerKernel({ ...base, kernelFunc });
  return true;
}
