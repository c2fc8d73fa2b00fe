// The BlazeGaze encoder (a TF.js LayersModel) run as a plan of fused TF.js ops instead of
// model.predict(): each Conv2D / DepthwiseConv2D carries its bias, and a ReLU that is its only
// consumer, in one tf.fused.* kernel. tf-layers adds a DepthwiseConv2D's bias in a separate op and
// never fuses a following ReLU layer; on the TF.js wasm backend those extra full-size passes cost
// about a fifth of the encoder (12.0 -> 9.6 ms in Node on this machine,
// benchmarks/blazegaze_runtime_browser.mjs for the browser). Same kernels, same weights (the
// model's own variables, no copies): answers equal predict()'s within float rounding (5e-8 here,
// web/test/unit/fused_encoder.test.js).
//
// Only the layer types the encoder uses are planned; for any other model fusedEncoder() returns
// null and the caller keeps model.predict().

const SUPPORTED = new Set(['InputLayer', 'Conv2D', 'DepthwiseConv2D', 'ReLU', 'Add', 'MaxPooling2D', 'Flatten']);

/** @param {any} layer @returns {string | null} why the layer cannot be planned, null if it can */
function unsupported(layer) {
  const c = layer.getConfig();
  const name = layer.getClassName();
  if (!SUPPORTED.has(name)) return `${name} layers`;
  if (c.dataFormat && c.dataFormat !== 'channelsLast') return `data format ${c.dataFormat}`;
  if (c.dilationRate && [].concat(c.dilationRate).some((d) => d !== 1)) return 'dilated convolutions';
  if (name === 'Conv2D' || name === 'DepthwiseConv2D') {
    if (!['linear', 'relu'].includes(c.activation)) return `activation ${c.activation}`;
    if (name === 'DepthwiseConv2D' && (c.depthMultiplier ?? 1) !== 1) return 'depth multiplier != 1';
    if (name === 'Conv2D' && c.groups != null && c.groups !== 1) return 'grouped convolutions';
  }
  if (name === 'ReLU' && ((c.maxValue ?? null) !== null || (c.negativeSlope ?? 0) !== 0 || (c.threshold ?? 0) !== 0)) return 'leaky or capped ReLU';
  return null;
}

/**
 * Plan the encoder as fused ops.
 * @param {any} tf  the @tensorflow/tfjs module
 * @param {any} model  tf.LayersModel with one input and one output
 * @returns {{predict: (x: any) => any, steps: number, reason: null} | {predict: null, steps: 0, reason: string}}
 *   predict(x) returns the output tensor (the caller disposes it); reason says why there is no plan
 */
export function fusedEncoder(tf, model) {
  if (model.inputs.length !== 1 || model.outputs.length !== 1) return { predict: null, steps: 0, reason: 'not one input and one output' };
  /** @type {Map<string, string[]>} layer name -> names of the layers it reads */
  const inbound = new Map();
  /** @type {Map<string, number>} how many layers read each layer */
  const readers = new Map();
  for (const layer of model.layers) {
    const why = unsupported(layer);
    if (why) return { predict: null, steps: 0, reason: `${layer.name}: ${why} are not planned` };
    if (layer.inboundNodes.length !== 1) return { predict: null, steps: 0, reason: `${layer.name} is shared` };
    const srcs = layer.inboundNodes[0].inboundLayers.map((l) => l.name);
    inbound.set(layer.name, srcs);
    for (const s of srcs) readers.set(s, (readers.get(s) ?? 0) + 1);
  }
  const outName = model.outputLayers[0].name;
  const byName = new Map(model.layers.map((l) => [l.name, l]));
  /** @type {Set<string>} ReLU layers folded into the conv before them */
  const folded = new Set();
  const steps = [];
  for (const layer of model.layers) {
    const name = layer.getClassName();
    const c = layer.getConfig();
    const srcs = inbound.get(layer.name);
    if (name === 'InputLayer') continue;
    if (name === 'Conv2D' || name === 'DepthwiseConv2D') {
      const [kernel, bias] = layer.getWeights();
      // fold the next layer if it is a plain ReLU that is this conv's only reader
      const next = model.layers.find((l) => inbound.get(l.name)?.includes(layer.name));
      let activation = c.activation === 'relu' ? 'relu' : 'linear';
      if (activation === 'linear' && readers.get(layer.name) === 1 && layer.name !== outName
          && next && next.getClassName() === 'ReLU') {
        activation = 'relu';
        folded.add(next.name);
      }
      const op = name === 'Conv2D' ? tf.fused.conv2d : tf.fused.depthwiseConv2d;
      const args = { filter: kernel, bias: c.useBias ? bias : undefined, strides: c.strides, pad: c.padding, activation };
      steps.push({ out: layer.name, run: (v) => op({ x: v.get(srcs[0]), ...args }) });
    } else if (name === 'ReLU') {
      if (folded.has(layer.name)) steps.push({ out: layer.name, run: (v) => v.get(srcs[0]) });
      else steps.push({ out: layer.name, run: (v) => tf.relu(v.get(srcs[0])) });
    } else if (name === 'Add') {
      steps.push({ out: layer.name, run: (v) => srcs.map((s) => v.get(s)).reduce((a, b) => tf.add(a, b)) });
    } else if (name === 'MaxPooling2D') {
      steps.push({ out: layer.name, run: (v) => tf.maxPool(v.get(srcs[0]), c.poolSize, c.strides, c.padding) });
    } else if (name === 'Flatten') {
      steps.push({ out: layer.name, run: (v) => { const x = v.get(srcs[0]); return tf.reshape(x, [x.shape[0], -1]); } });
    }
  }
  if (!byName.has(outName)) return { predict: null, steps: 0, reason: 'output layer not found' };
  const inName = model.inputLayers[0].name;
  return {
    steps: steps.length,
    reason: null,
    predict: (x) => tf.tidy(() => {
      const v = new Map([[inName, x]]);
      for (const s of steps) v.set(s.out, s.run(v));
      return v.get(outName);
    }),
  };
}
