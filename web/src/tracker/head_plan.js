// The BlazeGaze head (embedding, head pose -> point of gaze) evaluated in plain JavaScript for one
// frame. The head is tiny (concatenate, then Dense 16 -> 16 -> 2, about 9,000 multiply-adds), so a
// tf.LayersModel.predict() call per frame costs far more in dispatch (tensors, the layers engine,
// a read-back: about 1-1.5 ms on TF.js wasm here) than in arithmetic (microseconds). The plan holds
// copies of the head's weights, taken when it is made: GazeModel makes a new one whenever the head's
// weights change (adapt, setHeadWeights). Sums run in double precision, so answers equal predict()'s
// within float32 rounding (web/test/unit/head_plan.test.js).
//
// Only the head's own shape is planned: two inputs, one Concatenate of both, then a chain of Dense
// layers with linear or ReLU activations. For any other model headPlan() returns a reason and the
// caller keeps predict().

/**
 * @typedef {Object} HeadPlan
 * @property {(embedding: ArrayLike<number>, pose: ArrayLike<number>) => [number, number]} predict
 */

/**
 * @param {any} head  tf.LayersModel
 * @returns {{plan: HeadPlan, reason: null} | {plan: null, reason: string}}
 */
export function headPlan(head) {
  const no = (reason) => ({ plan: null, reason });
  if (head.inputs.length !== 2 || head.outputs.length !== 1) return no('not two inputs and one output');
  const inputNames = head.inputLayers.map((l) => l.name);
  /** @type {{w: Float64Array, b: Float64Array | null, nIn: number, nOut: number, relu: boolean}[]} */
  const dense = [];
  let sawConcat = false;
  let prev = null;
  for (const layer of head.layers) {
    const kind = layer.getClassName();
    if (kind === 'InputLayer') continue;
    if (layer.inboundNodes.length !== 1) return no(`${layer.name} is shared`);
    const srcs = layer.inboundNodes[0].inboundLayers.map((l) => l.name);
    const c = layer.getConfig();
    if (kind === 'Concatenate') {
      if (sawConcat || srcs.join() !== inputNames.join() || ![-1, 1].includes(c.axis ?? -1)) return no(`${layer.name}: not the concatenation of the two inputs`);
      sawConcat = true;
    } else if (kind === 'Dense') {
      if (!sawConcat || srcs.length !== 1 || srcs[0] !== prev) return no(`${layer.name}: not a chain after the concatenation`);
      if (!['linear', 'relu'].includes(c.activation)) return no(`${layer.name}: activation ${c.activation}`);
      const ws = layer.getWeights();
      const [nIn, nOut] = ws[0].shape;
      dense.push({ w: Float64Array.from(ws[0].dataSync()), b: c.useBias === false ? null : Float64Array.from(ws[1].dataSync()), nIn, nOut, relu: c.activation === 'relu' });
    } else {
      return no(`${layer.name}: ${kind} layers are not planned`);
    }
    prev = layer.name;
  }
  if (!dense.length || prev !== head.outputLayers[0].name || dense[dense.length - 1].nOut !== 2) return no('the output is not a Dense layer of 2 units');
  const [embDim, poseDim] = head.inputs.map((t) => t.shape[t.shape.length - 1]);
  if (dense[0].nIn !== embDim + poseDim) return no('the first Dense layer does not read both inputs');
  for (let i = 1; i < dense.length; i++) if (dense[i].nIn !== dense[i - 1].nOut) return no('Dense layer sizes do not chain');
  const bufs = [new Float64Array(embDim + poseDim), ...dense.map((d) => new Float64Array(d.nOut))];
  return {
    reason: null,
    plan: {
      predict(embedding, pose) {
        if (embedding.length !== embDim || pose.length !== poseDim) throw new RangeError(`head inputs: expected ${embDim} + ${poseDim} values, got ${embedding.length} + ${pose.length}`);
        const x0 = bufs[0];
        for (let i = 0; i < embDim; i++) x0[i] = embedding[i];
        for (let i = 0; i < poseDim; i++) x0[embDim + i] = pose[i];
        for (let k = 0; k < dense.length; k++) {
          const { w, b, nIn, nOut, relu } = dense[k];
          const x = bufs[k], y = bufs[k + 1];
          for (let o = 0; o < nOut; o++) y[o] = b ? b[o] : 0;
          for (let i = 0; i < nIn; i++) {
            const xi = x[i];
            const row = i * nOut;
            for (let o = 0; o < nOut; o++) y[o] += xi * w[row + o];
          }
          if (relu) for (let o = 0; o < nOut; o++) if (y[o] < 0) y[o] = 0;
        }
        const out = bufs[dense.length];
        return [Math.fround(out[0]), Math.fround(out[1])];
      },
    },
  };
}
