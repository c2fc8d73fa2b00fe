// Constant folding for TF.js graph models whose input shape is fixed. The attention face mesh was
// converted with a dynamic batch size, so its custom-op subgraphs recompute tensor shapes on every
// call (Shape, StridedSlice, Pack, Fill, Range, ...: 187 of its ~1,080 kernels). With the input
// fixed at [1, 192, 192, 3] those values never change: this evaluates them once and stores them
// as constants, so each frame dispatches only the kernels that depend on the image.

const TF_DTYPES = { float32: 'DT_FLOAT', int32: 'DT_INT32', bool: 'DT_BOOL' };

/**
 * Names of the nodes whose value does not depend on the input's values (only on constants and
 * on shapes, fixed here), and of those among them that a value-dependent node reads (the frontier).
 * @param {{node: Array<{name: string, op: string, input?: string[]}>}} topology
 * @returns {{statics: Set<string>, frontier: string[]}}
 */
export function staticNodes(topology) {
  const byName = new Map(topology.node.map((n) => [n.name, n]));
  const base = (input) => input.replace(/^\^/, '').split(':')[0];
  /** @type {Map<string, boolean>} */
  const memo = new Map();
  const isStatic = (name) => {
    if (memo.has(name)) return memo.get(name);
    const n = byName.get(name);
    let r;
    if (!n || n.op === 'Placeholder') r = false;
    else if (n.op === 'Const' || n.op === 'Shape') r = true;
    else {
      memo.set(name, false); // cycles (none in these graphs) count as dynamic
      r = (n.input ?? []).every((i) => isStatic(base(i)));
    }
    memo.set(name, r);
    return r;
  };
  const statics = new Set(topology.node.filter((n) => isStatic(n.name)).map((n) => n.name));
  const frontier = new Set();
  for (const n of topology.node) {
    if (statics.has(n.name)) continue;
    for (const i of n.input ?? []) {
      const b = base(i);
      if (statics.has(b) && byName.get(b).op !== 'Const') frontier.add(b);
    }
  }
  return { statics, frontier: [...frontier] };
}

function concatBuffers(parts) {
  const total = parts.reduce((s, p) => s + p.byteLength, 0);
  const out = new Uint8Array(total);
  let o = 0;
  for (const p of parts) {
    out.set(new Uint8Array(p), o);
    o += p.byteLength;
  }
  return out.buffer;
}

/**
 * Load a graph model from `artifacts` with its shape-only subgraphs folded into constants for the
 * given input shape. The folded nodes keep their names, so outputs and the rest of the graph are
 * untouched; results are identical (the folded values are the same numbers).
 * @param {any} tf  the caller's TF.js module
 * @param {any} artifacts  ModelArtifacts (modelTopology, weightSpecs, weightData) of a graph model
 * @param {number[]} inputShape  e.g. [1, 192, 192, 3]
 * @returns {Promise<{model: any, folded: number}>}  the model, and how many nodes became constants
 */
export async function loadFolded(tf, artifacts, inputShape) {
  const topology = artifacts.modelTopology;
  const { frontier } = staticNodes(topology);
  if (!frontier.length) return { model: await tf.loadGraphModel(tf.io.fromMemory(artifacts)), folded: 0 };
  const probe = await tf.loadGraphModel(tf.io.fromMemory(artifacts));
  const values = tf.tidy(() => {
    const outs = probe.execute(tf.zeros(inputShape), frontier);
    return (Array.isArray(outs) ? outs : [outs]).map((t) => ({ dtype: t.dtype, shape: t.shape, data: t.dataSync().slice() }));
  });
  probe.dispose();
  const byName = new Map(topology.node.map((n) => [n.name, n]));
  const base = (input) => input.replace(/^\^/, '').split(':')[0];
  // the graph's outputs: nodes nothing reads (kept as they are after folding)
  const read = new Set(topology.node.flatMap((n) => (n.input ?? []).map(base)));
  const outputs = topology.node.filter((n) => !read.has(n.name)).map((n) => n.name);
  const specs = [...artifacts.weightSpecs];
  const buffers = [Array.isArray(artifacts.weightData) ? concatBuffers(artifacts.weightData) : artifacts.weightData];
  frontier.forEach((name, i) => {
    const v = values[i];
    const tfType = TF_DTYPES[v.dtype];
    if (!tfType) throw new Error(`cannot fold ${name}: dtype ${v.dtype}`);
    const node = byName.get(name);
    node.op = 'Const';
    node.input = [];
    node.attr = { dtype: { type: tfType }, value: { tensor: { dtype: tfType, tensorShape: { dim: v.shape.map((d) => ({ size: String(d) })) } } } };
    specs.push({ name, shape: v.shape, dtype: v.dtype });
    buffers.push(v.dtype === 'bool' ? Uint8Array.from(v.data).buffer : v.data.buffer);
  });
  // drop what no output needs any more (the folded subgraphs), or they would become outputs
  const keep = new Set();
  const stack = [...outputs];
  while (stack.length) {
    const name = stack.pop();
    if (keep.has(name)) continue;
    keep.add(name);
    for (const i of byName.get(name)?.input ?? []) stack.push(base(i));
  }
  topology.node = topology.node.filter((n) => keep.has(n.name));
  const folded = { ...artifacts, modelTopology: topology, weightSpecs: specs, weightData: concatBuffers(buffers) };
  return { model: await tf.loadGraphModel(tf.io.fromMemory(folded)), folded: frontier.length };
}
