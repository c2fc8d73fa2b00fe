// Output correction: the last step of personalisation. Twin of webeyetrack/tracker/correction.py
// (the maths and the reasons are documented there). After the head's SGD steps, per axis:
//   corrected = p + gain * (p - meanP) + offset
//   offset = sum_j n_j (t_j - p_j) / (N (1 + offsetRidge))
//   gain = sum_j n_j (t_j - p_j)(p_j - meanP) / (sum_j n_j (p_j - meanP)^2 + gainRidge N)
// over calibration dots j (samples grouped by identical target, p_j their mean answer), fitted on
// the adapted head's answers to the calibration samples, in the model's output space.
// With the card's embedding_ridge, then the embedding readout: the residual t - corrected of each
// calibration frame regressed on its embedding (ridge, dual form, ridge relative to the mean
// variance per embedding dimension, at least the card's embedding_variance_floor), added to the
// corrected answer: readout(e) = offset + (e - mean) W.
// With the card's embedding_pose_subspace and embedding_pose_weight (mu), the readout's
// head-movement penalty mu tr(W^T P W), P = U^T diag(v) U: the directions in which moving the head
// moves the embedding (correction.py explains it); still the dual form, with
// A = ridge s I + mu P inverted in closed form: W = A^-1 Xc^T (Xc A^-1 Xc^T + N I)^-1 (R - meanR).
// With the card's response_map, every answer first goes through the inverse of the head's measured
// mean response (piecewise linear per axis between the knots, slope 1 beyond the end knots); the
// fit and the correction both act on the mapped answers (correction.py, "Response map").
// With the card's embedding_readout_fade {translation_cm, rotation_deg}, the readout's answer is
// weighted by exp(-(|o - oCal|^2 / s_cm^2 + |a - aCal|^2 / s_deg^2) / 2): o the frame's face origin
// (cm), a its (yaw, pitch, roll) in degrees, oCal and aCal their means over the calibration samples
// (correction.py, "Readout fade"): near the calibration pose the readout is unchanged, far from it
// the correction is the gain and offset alone.

/**
 * @typedef {{mean: Float64Array | number[], weights: Float64Array | number[], offset: [number, number]}} EmbeddingReadout
 *   weights: D x 2, row-major
 * @typedef {{pred: [number[], number[]], target: [number[], number[]]}} ResponseMap  knots per axis (x, y), increasing
 * @typedef {{anchor: number[], translationCm: number, rotationDeg: number}} ReadoutFade
 *   anchor: the calibration samples' mean head pose (HEAD_POSE_DIM values: face origin cm, yaw, pitch, roll deg)
 * @typedef {{meanP: [number, number], gain: [number, number], offset: [number, number], readout?: EmbeddingReadout | null,
 *   response?: ResponseMap | null, fade?: ReadoutFade | null}} OutputCorrection
 * @typedef {{basis: Float64Array, variances: Float64Array, rank: number, dim: number}} PoseSubspace
 *   basis: rank x dim orthonormal rows, row-major
 */

/** A frame's head pose as the readout fade reads it: face origin x, y, z (cm), yaw, pitch, roll (deg). */
export const HEAD_POSE_DIM = 6;

/**
 * A readout fade, checked (correction.py's ReadoutFade).
 * @param {any} f {anchor, translationCm, rotationDeg}
 * @returns {ReadoutFade}
 */
export function checkReadoutFade(f) {
  const anchor = Array.from(f?.anchor ?? [], Number);
  if (anchor.length !== HEAD_POSE_DIM || !anchor.every(Number.isFinite)) throw new Error(`readout fade: the anchor needs ${HEAD_POSE_DIM} finite numbers, got ${JSON.stringify(f?.anchor)}`);
  const t = Number(f.translationCm), r = Number(f.rotationDeg);
  if (!(t > 0 && r > 0)) throw new Error(`readout fade: translationCm and rotationDeg must be > 0, got ${f.translationCm}, ${f.rotationDeg}`);
  return { anchor, translationCm: t, rotationDeg: r };
}

/** @param {ReadoutFade} f @param {ArrayLike<number>} head @returns {number} the readout's weight in (0, 1] */
export function readoutFadeWeight(f, head) {
  if (!head || head.length !== HEAD_POSE_DIM) throw new RangeError(`readout fade: a head pose has ${HEAD_POSE_DIM} values, got ${head?.length}`);
  let dt = 0, dr = 0;
  for (let k = 0; k < 3; k++) dt += (head[k] - f.anchor[k]) ** 2;
  for (let k = 3; k < 6; k++) dr += (head[k] - f.anchor[k]) ** 2;
  return Math.exp(-0.5 * (dt / f.translationCm ** 2 + dr / f.rotationDeg ** 2));
}

/**
 * The card's embedding_pose_subspace, checked (correction.py's PoseSubspace.from_dict).
 * @param {any} d  {basis: number[][], variances: number[]}
 * @returns {PoseSubspace}
 */
export function parsePoseSubspace(d) {
  const rows = d?.basis, v = d?.variances;
  if (!Array.isArray(rows) || !Array.isArray(v) || !rows.length || rows.length !== v.length) {
    throw new Error('pose subspace: needs \'basis\' (m rows of D numbers) and \'variances\' (m numbers)');
  }
  const dim = rows[0]?.length ?? 0;
  if (!dim || rows.some((r) => !Array.isArray(r) || r.length !== dim)) throw new Error('pose subspace: basis rows of different lengths');
  const basis = new Float64Array(rows.length * dim);
  rows.forEach((r, i) => r.forEach((x, k) => { basis[i * dim + k] = Number(x); }));
  const variances = Float64Array.from(v, Number);
  if (![...basis, ...variances].every(Number.isFinite) || variances.some((x) => x < 0)) throw new Error('pose subspace: values must be finite, variances >= 0');
  for (let i = 0; i < rows.length; i++) {
    for (let j = 0; j <= i; j++) {
      let dot = 0;
      for (let k = 0; k < dim; k++) dot += basis[i * dim + k] * basis[j * dim + k];
      if (Math.abs(dot - (i === j ? 1 : 0)) > 1e-4) throw new Error('pose subspace: the basis rows must be orthonormal');
    }
  }
  return { basis, variances, rank: rows.length, dim };
}

/**
 * The card's (or a stored correction's) response map, checked (correction.py's ResponseMap).
 * @param {any} d  {x: {pred, target}, y: {pred, target}}
 * @returns {ResponseMap}
 */
export function parseResponseMap(d) {
  /** @type {any} */
  const out = { pred: [], target: [] };
  for (const ax of ['x', 'y']) {
    const p = d?.[ax]?.pred, t = d?.[ax]?.target;
    if (!Array.isArray(p) || !Array.isArray(t) || p.length < 2 || p.length !== t.length) {
      throw new Error('response map: each axis needs >= 2 knots, as many answers as targets');
    }
    const pn = p.map(Number), tn = t.map(Number);
    if (![...pn, ...tn].every(Number.isFinite)) throw new Error('response map: knots must be finite');
    for (let k = 1; k < pn.length; k++) {
      if (!(pn[k] > pn[k - 1]) || !(tn[k] > tn[k - 1])) throw new Error('response map: answers and targets must both increase strictly along the knots');
    }
    out.pred.push(pn);
    out.target.push(tn);
  }
  return out;
}

/**
 * h(p): an answer through the response map (inverse of the head's mean response).
 * @param {ResponseMap} m @param {[number, number]} p @returns {[number, number]}
 */
export function applyResponseMap(m, p) {
  /** @type {[number, number]} */
  const out = [0, 0];
  for (let a = 0; a < 2; a++) {
    const kp = m.pred[a], kt = m.target[a], x = p[a], last = kp.length - 1;
    if (x < kp[0]) out[a] = x + (kt[0] - kp[0]);
    else if (x > kp[last]) out[a] = x + (kt[last] - kp[last]);
    else {
      let k = 0;
      while (k < last - 1 && x > kp[k + 1]) k++;
      out[a] = kt[k] + (x - kp[k]) * (kt[k + 1] - kt[k]) / (kp[k + 1] - kp[k]);
    }
  }
  return out;
}

/**
 * The card's adaptation.output_correction, checked; null when the card has none.
 * @param {any} card
 * @returns {{gainRidge: number, offsetRidge: number, embeddingRidge: number | null, embeddingVarianceFloor: number,
 *   embeddingPoseWeight?: number, embeddingPoseSubspace?: PoseSubspace, responseMap?: ResponseMap, readoutFade?: [number, number]} | null}
 */
export function cardCorrectionOptions(card) {
  const oc = card?.adaptation?.output_correction;
  if (oc === undefined || oc === null) return null;
  const g = Number(oc.gain_ridge), o = Number(oc.offset_ridge);
  if (!Number.isFinite(g) || !Number.isFinite(o) || g < 0 || o < 0) {
    throw new Error(`model card: adaptation.output_correction needs gain_ridge and offset_ridge >= 0, got ${JSON.stringify(oc)}`);
  }
  let e = oc.embedding_ridge ?? null;
  if (e !== null) {
    e = Number(e);
    if (!(Number.isFinite(e) && e > 0)) throw new Error(`model card: output_correction.embedding_ridge must be a number > 0 (or absent), got ${JSON.stringify(oc.embedding_ridge)}`);
  }
  const floor = Number(oc.embedding_variance_floor ?? 0);
  if (!(Number.isFinite(floor) && floor >= 0)) throw new Error(`model card: output_correction.embedding_variance_floor must be a number >= 0, got ${JSON.stringify(oc.embedding_variance_floor)}`);
  /** @type {{gainRidge: number, offsetRidge: number, embeddingRidge: number | null, embeddingVarianceFloor: number, embeddingPoseWeight?: number, embeddingPoseSubspace?: PoseSubspace, responseMap?: ResponseMap, readoutFade?: [number, number]}} */
  const opts = { gainRidge: g, offsetRidge: o, embeddingRidge: e, embeddingVarianceFloor: floor };
  if (oc.embedding_pose_weight !== undefined && oc.embedding_pose_weight !== null) {
    const mu = Number(oc.embedding_pose_weight);
    if (!(Number.isFinite(mu) && mu >= 0)) throw new Error(`model card: output_correction.embedding_pose_weight must be a number >= 0, got ${JSON.stringify(oc.embedding_pose_weight)}`);
    if (oc.embedding_pose_subspace === undefined || oc.embedding_pose_subspace === null) throw new Error('model card: output_correction.embedding_pose_weight needs embedding_pose_subspace');
    if (e === null) throw new Error('model card: output_correction.embedding_pose_weight needs embedding_ridge (it acts on the readout)');
    opts.embeddingPoseWeight = mu;
    opts.embeddingPoseSubspace = parsePoseSubspace(oc.embedding_pose_subspace);
  }
  if (oc.response_map !== undefined && oc.response_map !== null) opts.responseMap = parseResponseMap(oc.response_map);
  const fade = oc.embedding_readout_fade;
  if (fade !== undefined && fade !== null) {
    if (e === null) throw new Error('model card: output_correction.embedding_readout_fade needs embedding_ridge (it acts on the readout)');
    const t = Number(fade?.translation_cm), r = Number(fade?.rotation_deg);
    if (typeof fade !== 'object' || !(Number.isFinite(t) && t > 0 && Number.isFinite(r) && r > 0)) {
      throw new Error(`model card: output_correction.embedding_readout_fade needs translation_cm and rotation_deg > 0, got ${JSON.stringify(fade)}`);
    }
    opts.readoutFade = [t, r];
  }
  return opts;
}

/**
 * Solve the symmetric positive definite system A x = B (A n x n, B n x 2, row-major) by Cholesky.
 * @param {Float64Array} A  overwritten with its factor
 * @param {Float64Array} B  overwritten with the solution
 * @param {number} n
 */
function choleskySolve(A, B, n) {
  for (let j = 0; j < n; j++) {
    let d = A[j * n + j];
    for (let k = 0; k < j; k++) d -= A[j * n + k] * A[j * n + k];
    if (!(d > 0)) throw new Error('embedding readout: the system is not positive definite');
    const l = Math.sqrt(d);
    A[j * n + j] = l;
    for (let i = j + 1; i < n; i++) {
      let v = A[i * n + j];
      for (let k = 0; k < j; k++) v -= A[i * n + k] * A[j * n + k];
      A[i * n + j] = v / l;
    }
  }
  for (let c = 0; c < 2; c++) {
    for (let i = 0; i < n; i++) {
      let v = B[i * 2 + c];
      for (let k = 0; k < i; k++) v -= A[i * n + k] * B[k * 2 + c];
      B[i * 2 + c] = v / A[i * n + i];
    }
    for (let i = n - 1; i >= 0; i--) {
      let v = B[i * 2 + c];
      for (let k = i + 1; k < n; k++) v -= A[k * n + i] * B[k * 2 + c];
      B[i * 2 + c] = v / A[i * n + i];
    }
  }
}

/** At most this many samples fit the readout, evenly spaced (correction.py's READOUT_MAX_SAMPLES). */
export const READOUT_MAX_SAMPLES = 360;

/** @param {number} n @param {number} [cap] @returns {number[]} correction.py's readout_sample_indices */
export function readoutSampleIndices(n, cap = READOUT_MAX_SAMPLES) {
  if (n <= cap) return Array.from({ length: n }, (_, i) => i);
  return Array.from({ length: cap }, (_, i) => Math.floor((i * n) / cap));
}

/**
 * Ridge regression of the residuals on the embeddings (correction.py's fit_embedding_readout).
 * @param {ArrayLike<number>[]} embeddings  N x D
 * @param {ArrayLike<number>[]} residuals  N x [x, y]
 * @param {number} ridge  > 0
 * @param {number} [varianceFloor]  the least per-dimension variance the ridge is relative to
 * @param {PoseSubspace | null} [poseSubspace]  with poseWeight > 0: the head-movement penalty
 * @param {number} [poseWeight]  mu
 * @returns {EmbeddingReadout}
 */
export function fitEmbeddingReadout(embeddings, residuals, ridge, varianceFloor = 0, poseSubspace = null, poseWeight = 0) {
  if (!embeddings.length || embeddings.length !== residuals.length) throw new Error(`fitEmbeddingReadout: need matching non-empty arrays, got ${embeddings.length} and ${residuals.length}`);
  if (!(ridge > 0)) throw new Error(`fitEmbeddingReadout: ridge must be > 0, got ${ridge}`);
  if (!(varianceFloor >= 0)) throw new Error(`fitEmbeddingReadout: varianceFloor must be >= 0, got ${varianceFloor}`);
  if (!(poseWeight >= 0)) throw new Error(`fitEmbeddingReadout: poseWeight must be >= 0, got ${poseWeight}`);
  if (poseWeight > 0 && (!poseSubspace || poseSubspace.dim !== embeddings[0].length)) {
    throw new Error(`fitEmbeddingReadout: poseWeight needs a pose subspace of ${embeddings[0].length} dimensions`);
  }
  const keep = readoutSampleIndices(embeddings.length);
  if (keep.length < embeddings.length) {
    embeddings = keep.map((i) => embeddings[i]);
    residuals = keep.map((i) => residuals[i]);
  }
  const n = embeddings.length;
  const d = embeddings[0].length;
  const mean = new Float64Array(d);
  for (const e of embeddings) {
    if (e.length !== d) throw new Error('fitEmbeddingReadout: embeddings of different lengths');
    for (let k = 0; k < d; k++) mean[k] += e[k];
  }
  for (let k = 0; k < d; k++) mean[k] /= n;
  const xc = new Float64Array(n * d);
  embeddings.forEach((e, i) => { for (let k = 0; k < d; k++) xc[i * d + k] = e[k] - mean[k]; });
  const meanR = [0, 0];
  for (const r of residuals) { meanR[0] += r[0] / n; meanR[1] += r[1] / n; }
  const K = new Float64Array(n * n);
  let trace = 0;
  for (let i = 0; i < n; i++) {
    for (let j = 0; j <= i; j++) {
      let v = 0;
      for (let k = 0; k < d; k++) v += xc[i * d + k] * xc[j * d + k];
      K[i * n + j] = v;
      K[j * n + i] = v;
    }
    trace += K[i * n + i];
  }
  const s = Math.max(trace / (n * d), varianceFloor);
  const weights = new Float64Array(d * 2);
  if (s > 1e-30 && poseWeight > 0 && poseSubspace) {
    // with Z = Xc U^T (N x m) and c = mu v / (ridge s + mu v):
    //   Xc A^-1 Xc^T = (K - Z diag(c) Z^T) / (ridge s),  alpha = (that + N I)^-1 (R - meanR),
    //   W = A^-1 Xc^T alpha = (Xc^T alpha - U^T (c * (Z^T alpha))) / (ridge s)
    const { basis: u, variances: v, rank: m } = poseSubspace;
    const lam = ridge * s;
    const c = Float64Array.from(v, (x) => (poseWeight * x) / (lam + poseWeight * x));
    const z = new Float64Array(n * m);
    for (let i = 0; i < n; i++) {
      for (let a = 0; a < m; a++) {
        let p = 0;
        for (let k = 0; k < d; k++) p += xc[i * d + k] * u[a * d + k];
        z[i * m + a] = p;
      }
    }
    for (let i = 0; i < n; i++) {
      for (let j = 0; j <= i; j++) {
        let q = 0;
        for (let a = 0; a < m; a++) q += z[i * m + a] * c[a] * z[j * m + a];
        const g = (K[i * n + j] - q) / lam;
        K[i * n + j] = g;
        K[j * n + i] = g;
      }
      K[i * n + i] += n;
    }
    const alpha = new Float64Array(n * 2);
    residuals.forEach((r, i) => { alpha[2 * i] = r[0] - meanR[0]; alpha[2 * i + 1] = r[1] - meanR[1]; });
    choleskySolve(K, alpha, n);
    const za = new Float64Array(m * 2);
    for (let i = 0; i < n; i++) {
      for (let a = 0; a < m; a++) {
        za[2 * a] += z[i * m + a] * alpha[2 * i] * c[a];
        za[2 * a + 1] += z[i * m + a] * alpha[2 * i + 1] * c[a];
      }
      for (let k = 0; k < d; k++) {
        weights[2 * k] += xc[i * d + k] * alpha[2 * i];
        weights[2 * k + 1] += xc[i * d + k] * alpha[2 * i + 1];
      }
    }
    for (let a = 0; a < m; a++) {
      for (let k = 0; k < d; k++) {
        weights[2 * k] -= u[a * d + k] * za[2 * a];
        weights[2 * k + 1] -= u[a * d + k] * za[2 * a + 1];
      }
    }
    for (let k = 0; k < 2 * d; k++) weights[k] /= lam;
  } else if (s > 1e-30) {
    for (let i = 0; i < n; i++) K[i * n + i] += ridge * n * s;
    const alpha = new Float64Array(n * 2);
    residuals.forEach((r, i) => { alpha[2 * i] = r[0] - meanR[0]; alpha[2 * i + 1] = r[1] - meanR[1]; });
    choleskySolve(K, alpha, n);
    for (let i = 0; i < n; i++) {
      for (let k = 0; k < d; k++) {
        weights[2 * k] += xc[i * d + k] * alpha[2 * i];
        weights[2 * k + 1] += xc[i * d + k] * alpha[2 * i + 1];
      }
    }
  }
  return { mean, weights, offset: [meanR[0], meanR[1]] };
}

/** @param {EmbeddingReadout} r @param {ArrayLike<number>} embedding @returns {[number, number]} */
export function applyEmbeddingReadout(r, embedding) {
  const d = r.mean.length;
  if (embedding.length !== d) throw new RangeError(`embedding readout: expected ${d} embedding values, got ${embedding.length}`);
  let x = r.offset[0], y = r.offset[1];
  for (let k = 0; k < d; k++) {
    const v = embedding[k] - r.mean[k];
    x += v * r.weights[2 * k];
    y += v * r.weights[2 * k + 1];
  }
  return [x, y];
}

/**
 * @param {ArrayLike<number>[]} pred  N answers [x, y]
 * @param {ArrayLike<number>[]} target  N targets [x, y]
 * @param {{gainRidge: number, offsetRidge: number, embeddingRidge?: number | null, embeddingVarianceFloor?: number,
 *   embeddingPoseWeight?: number, embeddingPoseSubspace?: PoseSubspace | null, responseMap?: ResponseMap | null,
 *   readoutFade?: [number, number] | null}} o  readoutFade: (translation cm, rotation deg)
 * @param {ArrayLike<number>[] | null} [embeddings]  N embeddings (needed with embeddingRidge)
 * @param {ArrayLike<number>[] | null} [headPoses]  N head poses (HEAD_POSE_DIM each; needed with readoutFade)
 * @returns {OutputCorrection}
 */
export function fitOutputCorrection(pred, target, { gainRidge, offsetRidge, embeddingRidge = null, embeddingVarianceFloor = 0, embeddingPoseWeight = 0, embeddingPoseSubspace = null, responseMap = null, readoutFade = null }, embeddings = null, headPoses = null) {
  const n = pred.length;
  if (!n || n !== target.length) throw new Error(`fitOutputCorrection: need matching non-empty arrays, got ${n} and ${target.length}`);
  if (responseMap) pred = pred.map((p) => applyResponseMap(responseMap, [p[0], p[1]]));
  // dots: samples with the exact same target
  /** @type {Map<string, {n: number, p: [number, number], t: [number, number]}>} */
  const dots = new Map();
  for (let i = 0; i < n; i++) {
    const key = `${target[i][0]},${target[i][1]}`;
    const g = dots.get(key) ?? { n: 0, p: [0, 0], t: [Number(target[i][0]), Number(target[i][1])] };
    g.n += 1;
    g.p[0] += pred[i][0];
    g.p[1] += pred[i][1];
    dots.set(key, g);
  }
  /** @type {OutputCorrection} */
  const c = { meanP: [0, 0], gain: [0, 0], offset: [0, 0] };
  for (let a = 0; a < 2; a++) {
    let mean = 0;
    for (let i = 0; i < n; i++) mean += pred[i][a];
    mean /= n;
    let sr = 0, srd = 0, sdd = 0;
    for (const g of dots.values()) {
      const pj = g.p[a] / g.n, r = g.t[a] - pj, d = pj - mean;
      sr += g.n * r; srd += g.n * r * d; sdd += g.n * d * d;
    }
    const den = sdd + gainRidge * n;
    c.meanP[a] = mean;
    c.offset[a] = sr / (n * (1 + offsetRidge));
    c.gain[a] = den > 1e-15 ? srd / den : 0;
  }
  if (embeddingRidge !== null && embeddingRidge !== undefined) {
    if (!embeddings) throw new Error('fitOutputCorrection: embeddingRidge needs the samples\' embeddings');
    const residuals = pred.map((p, i) => {
      const q = applyOutputCorrection(c, [p[0], p[1]]); // c has no response map yet: pred is already mapped
      return [target[i][0] - q[0], target[i][1] - q[1]];
    });
    c.readout = fitEmbeddingReadout(embeddings, residuals, embeddingRidge, embeddingVarianceFloor, embeddingPoseSubspace, embeddingPoseWeight);
    if (readoutFade) {
      if (!headPoses || headPoses.length !== n || headPoses.some((h) => !h || h.length !== HEAD_POSE_DIM)) {
        throw new Error(`fitOutputCorrection: readoutFade needs the samples' head poses (${n} x ${HEAD_POSE_DIM})`);
      }
      const anchor = new Array(HEAD_POSE_DIM).fill(0);
      for (const h of headPoses) for (let k = 0; k < HEAD_POSE_DIM; k++) anchor[k] += h[k];
      c.fade = checkReadoutFade({ anchor: anchor.map((v) => v / n), translationCm: readoutFade[0], rotationDeg: readoutFade[1] });
    }
  }
  if (responseMap) c.response = responseMap;
  return c;
}

/**
 * @param {OutputCorrection} c @param {[number, number]} p
 * @param {ArrayLike<number> | null} [embedding]  the frame's embedding (needed when c has a readout)
 * @param {ArrayLike<number> | null} [head]  the frame's head pose (HEAD_POSE_DIM; needed when c has a readout fade)
 * @returns {[number, number]}
 */
export function applyOutputCorrection(c, p, embedding = null, head = null) {
  if (c.response) p = applyResponseMap(c.response, p);
  const q = [p[0] + c.gain[0] * (p[0] - c.meanP[0]) + c.offset[0], p[1] + c.gain[1] * (p[1] - c.meanP[1]) + c.offset[1]];
  if (!c.readout) return /** @type {[number, number]} */ (q);
  if (!embedding) throw new Error('this correction reads the embedding: pass the frame\'s embedding');
  const r = applyEmbeddingReadout(c.readout, embedding);
  if (c.fade) {
    if (!head) throw new Error('this correction fades its readout with the head pose: pass the frame\'s head pose');
    const w = readoutFadeWeight(c.fade, head);
    return [q[0] + w * r[0], q[1] + w * r[1]];
  }
  return [q[0] + r[0], q[1] + r[1]];
}

/** A stored correction (IndexedDB, worker messages), checked; null for null/undefined. @returns {OutputCorrection | null} */
export function checkCorrection(c) {
  if (c === undefined || c === null) return null;
  const ok = (v) => Array.isArray(v) && v.length === 2 && v.every(Number.isFinite);
  if (!ok(c.meanP) || !ok(c.gain) || !ok(c.offset)) throw new Error(`bad output correction ${JSON.stringify(c)}`);
  /** @type {OutputCorrection} */
  const out = { meanP: [...c.meanP], gain: [...c.gain], offset: [...c.offset] };
  if (c.readout) {
    const r = c.readout;
    const finite = (v) => v && typeof v.length === 'number' && Array.prototype.every.call(v, Number.isFinite);
    if (!finite(r.mean) || !finite(r.weights) || r.weights.length !== 2 * r.mean.length || !ok(Array.from(r.offset ?? []))) {
      throw new Error('bad output correction: its embedding readout needs mean (D), weights (2 D) and offset (2)');
    }
    out.readout = { mean: Float64Array.from(r.mean), weights: Float64Array.from(r.weights), offset: [r.offset[0], r.offset[1]] };
    if (c.fade) out.fade = checkReadoutFade(c.fade);
  }
  if (c.response) out.response = parseResponseMap({ x: { pred: c.response.pred[0], target: c.response.target[0] }, y: { pred: c.response.pred[1], target: c.response.target[1] } });
  return out;
}
