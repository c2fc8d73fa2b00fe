// BlazeGaze in TF.js: encoder (eye patch -> embedding), gaze head ((embedding, pose) -> point of
// gaze), and on-device personalisation exactly as the model card's `adaptation` section says.
// TF.js is passed in (`tf`), so this module runs in a Web Worker, on the main thread or in Node.
//
// Model directory layout (training/blazegaze/export.py): model_card.json, encoder/model.json,
// head/model.json (+ weight shards). The card's `adaptation` gives: adapt_layers (head layer names
// that adapt; every other weight is frozen), optimizer ('sgd'), learning_rate, steps, the loss
// (mean over samples of the squared PoG error, all samples in one batch every step), start_from
// (the shipped head weights, every time calibration restarts) and input_normalisation
// (patch = uint8 / 255; head pose = [R row-major (9), face_origin_cm / S (3)]) and, optionally,
// output_correction (the per-axis correction of correction.js fitted after the head steps).

import { DEFAULT_CAMERA_OFFSET_CM, DEFAULT_SCREEN_HEIGHT_CM, DEFAULT_SCREEN_WIDTH_CM, HEAD_POSE_METHODS } from '../constants.js';
import { EYE_FEATURE_NAMES } from '../geometry/frame.js';
import { eulerAnglesDeg } from '../geometry/head_pose.js';
import { Screen } from '../geometry/screen.js';
import { applyOutputCorrection, cardCorrectionOptions, checkCorrection, fitOutputCorrection } from './correction.js';
import { fusedEncoder } from './fused_encoder.js';
import { headPlan } from './head_plan.js';
import { chooseEncoderRuntime, DEFAULT_ORT_BASE, importOrt, OnnxEncoder } from './onnx_encoder.js';

/**
 * @typedef {Object} ModelCard  the parts of webeyetrack-model-card/1 the tracker uses
 * @property {string} name
 * @property {string} format
 * @property {boolean} [test_fixture]
 * @property {{encoder: string, head: string | null, encoder_onnx?: string}} files  encoder_onnx: the same encoder as ONNX (optional)
 * @property {{patch: number[], head_pose: number[]}} inputs
 * @property {number} embedding_dim
 * @property {{width_cm: number, height_cm: number, camera_offset_cm: number}} [output_screen]  the screen the PoG is normalised on
 * @property {{adapt_layers: string[], optimizer: string, learning_rate: number, steps: number,
 *             input_normalisation: {head_pose: string, face_origin_scale_cm: number}}} adaptation
 *
 * @typedef {{embedding: Float32Array, pose: Float32Array, target: [number, number]}} AdaptSample
 * @typedef {{name: string, shape: number[], data: Float32Array}} NamedWeight
 * @typedef {{samples: number, steps: number, learningRate: number, startLoss: number, finalLoss: number, ms: number,
 *            correction: import('./correction.js').OutputCorrection | null}} AdaptResult
 */

/** The face-origin scale S (cm): the card's adaptation.input_normalisation.face_origin_scale_cm. */
export function faceOriginScale(card) {
  const value = card?.adaptation?.input_normalisation?.face_origin_scale_cm;
  if (typeof value !== 'number' || !Number.isFinite(value) || !(value > 0)) {
    throw new Error('model card: the face-origin scale adaptation.input_normalisation.face_origin_scale_cm must be a positive '
      + `number of cm (got ${JSON.stringify(value)}; cards exported before it was a field need a re-export)`);
  }
  return value;
}

/**
 * The head-pose method the model's pose inputs were computed with (card geometry); cards written
 * before the field existed were all trained on 'paper'. Twin of card_head_pose_method().
 * @param {any} card @returns {string}
 */
export function cardHeadPoseMethod(card) {
  const method = card?.geometry?.head_pose_method ?? 'paper';
  if (!HEAD_POSE_METHODS.includes(method)) {
    throw new Error(`model card: geometry.head_pose_method ${JSON.stringify(method)} is not one of ${JSON.stringify(HEAD_POSE_METHODS)}`);
  }
  return method;
}

/** Width of the head-pose part of the head input: R (9) and the scaled face origin (3). */
export const POSE_DIM = 12;

/**
 * The card's adaptation.input_normalisation.eye_features as {mean, std}, or null when the head takes
 * no eye features. Its names must be FrameGeometry's, in order, and inputs.head_pose 12 + 6 wide.
 * Twin of eye_feature_norm() in gaze_model.py.
 * @param {any} card @returns {{mean: Float32Array, std: Float32Array} | null}
 */
export function eyeFeatureNorm(card) {
  const norm = card?.adaptation?.input_normalisation?.eye_features;
  const width = card?.inputs?.head_pose?.[0] ?? POSE_DIM;
  if (norm == null) {
    if (width !== POSE_DIM) throw new Error(`model card: the head input is ${width} wide but the card gives no eye-feature normalisation`);
    return null;
  }
  const names = Array.isArray(norm.names) ? norm.names : [];
  if (names.length !== EYE_FEATURE_NAMES.length || names.some((n, i) => n !== EYE_FEATURE_NAMES[i])) {
    throw new Error(`model card: eye_features.names ${JSON.stringify(names)} are not this tracker's ${JSON.stringify(EYE_FEATURE_NAMES)}`);
  }
  const n = names.length;
  if (!Array.isArray(norm.mean) || norm.mean.length !== n || !Array.isArray(norm.std) || norm.std.length !== n) {
    throw new Error('model card: eye_features needs a mean and a std per feature');
  }
  const mean = Float32Array.from(norm.mean);
  const std = Float32Array.from(norm.std);
  if (![...mean].every(Number.isFinite) || ![...std].every((v) => Number.isFinite(v) && v > 0)) {
    throw new Error('model card: eye_features mean must be finite and std positive');
  }
  if (width !== POSE_DIM + n) throw new Error(`model card: the head input is ${width} wide, not ${POSE_DIM} + ${n} eye features`);
  return { mean, std };
}

/**
 * The screen the model's PoG is normalised on (card `output_screen`; cards written before it existed
 * were all trained on the default screen). Twin of output_screen() in gaze_model.py.
 * @param {any} card @returns {Screen}
 */
export function outputScreen(card) {
  const sc = card?.output_screen ?? {};
  try {
    return new Screen({
      widthCm: Number(sc.width_cm ?? DEFAULT_SCREEN_WIDTH_CM),
      heightCm: Number(sc.height_cm ?? DEFAULT_SCREEN_HEIGHT_CM),
      cameraOffsetCm: Number(sc.camera_offset_cm ?? DEFAULT_CAMERA_OFFSET_CM),
    });
  } catch (e) {
    throw new Error(`model card: bad output_screen ${JSON.stringify(sc)} (${/** @type {Error} */ (e).message})`, { cause: e });
  }
}

/** Check the card has what the tracker needs; throws a clear error otherwise. @param {any} card */
export function checkCard(card) {
  if (!card || card.format !== 'webeyetrack-model-card/1') {
    throw new Error(`not a BlazeGaze model card (format ${JSON.stringify(card?.format)}; expected "webeyetrack-model-card/1")`);
  }
  if (!card.files?.encoder || !card.files?.head) throw new Error('model card: files.encoder and files.head are required (export with export.export_head)');
  const a = card.adaptation;
  if (!a || !Array.isArray(a.adapt_layers) || !a.adapt_layers.length) throw new Error('model card: adaptation.adapt_layers missing');
  if (a.optimizer !== 'sgd') throw new Error(`model card: optimizer ${a.optimizer} is not supported (only sgd)`);
  if (!(a.learning_rate > 0) || !(Number.isInteger(a.steps) && a.steps > 0)) throw new Error('model card: adaptation.learning_rate and steps must be positive');
  faceOriginScale(card);
  eyeFeatureNorm(card);
  cardHeadPoseMethod(card);
  outputScreen(card);
  cardCorrectionOptions(card);
  return card;
}

/**
 * The head pose the readout fade reads (correction.js HEAD_POSE_DIM: face origin cm, then
 * eulerAnglesDeg) of one head input (poseVector's R row-major and face origin / scaleCm). Twin of
 * gaze_model.py's head_pose_of_input.
 * @param {ArrayLike<number>} pose @param {number} scaleCm @returns {number[]}
 */
export function headPoseOfInput(pose, scaleCm) {
  const R = [[pose[0], pose[1], pose[2]], [pose[3], pose[4], pose[5]], [pose[6], pose[7], pose[8]]];
  return [pose[9] * scaleCm, pose[10] * scaleCm, pose[11] * scaleCm, ...eulerAnglesDeg(R)];
}

/**
 * The gaze head's second input: [R row-major (9), faceOriginCm / scaleCm (3)], then, for a model
 * whose card has eye-feature normalisation (eyeFeatureNorm), the frame's eye features as
 * (value - mean) / std (18 in all). Twin of pose_vector() in gaze_model.py.
 * @param {number[][]} R 3x3 rows (head -> camera) @param {ArrayLike<number>} faceOriginCm @param {number} scaleCm
 * @param {ArrayLike<number> | null} [eyeFeatures]  FrameFeatures.eyeFeatures
 * @param {{mean: Float32Array, std: Float32Array} | null} [eyeNorm]
 * @returns {Float32Array} 12 (or 18)
 */
export function poseVector(R, faceOriginCm, scaleCm, eyeFeatures = null, eyeNorm = null) {
  const pose = [...R[0], ...R[1], ...R[2], faceOriginCm[0] / scaleCm, faceOriginCm[1] / scaleCm, faceOriginCm[2] / scaleCm];
  if (eyeNorm) {
    if (!eyeFeatures) throw new Error("this model's head takes the eye features: pass FrameFeatures.eyeFeatures");
    for (let i = 0; i < eyeNorm.mean.length; i++) pose.push((eyeFeatures[i] - eyeNorm.mean[i]) / eyeNorm.std[i]);
  }
  return Float32Array.from(pose);
}

export class GazeModel {
  /**
   * @param {any} tf  the @tensorflow/tfjs module
   * @param {ModelCard} card
   * @param {any} encoder  tf.LayersModel
   * @param {any} head  tf.LayersModel
   * @param {{fuseEncoder?: boolean, planHead?: boolean}} [opts]  fuseEncoder (default true): run the TF.js
   *   encoder as fused ops (fused_encoder.js; same answers, about 20 % faster on wasm) when its layers
   *   allow; planHead (default true): predict() runs the head in plain JavaScript (head_plan.js; same
   *   answers within float32 rounding, without a TF.js call per frame) when its layers allow
   */
  constructor(tf, card, encoder, head, { fuseEncoder = true, planHead = true } = {}) {
    this.tf = tf;
    this.card = checkCard(card);
    this.encoder = encoder;
    this.head = head;
    const plan = fuseEncoder ? fusedEncoder(tf, encoder) : { predict: null, reason: 'fuseEncoder: false' };
    /** how embed() runs the TF.js encoder: 'fused' ops or the LayersModel's 'layers' predict */
    this.encoderGraph = plan.predict ? 'fused' : 'layers';
    /** @type {(x: any) => any} patch batch -> embedding tensor */
    this.encoderPredict = plan.predict ?? ((x) => encoder.predict(x));
    /** @type {Float32Array | null} embed()'s input buffer (patch / 255), reused across frames */
    this._embedIn = null;
    const probe = planHead ? headPlan(head) : { plan: null, reason: 'planHead: false' };
    /** @type {import('./head_plan.js').HeadPlan | null} the current head weights as a plain-JS plan (null: made again on next use) */
    this._headPlan = probe.plan;
    /** how predict() runs the head: 'js' (head_plan.js) or the LayersModel's 'layers' predict, and why */
    this.headRuntime = probe.plan ? { runtime: 'js', reason: 'plain-JS head (head_plan.js)' } : { runtime: 'layers', reason: probe.reason };
    this.poseScaleCm = faceOriginScale(card);
    /** mean and std of the eye features the head input carries; null when it takes none */
    this.eyeNorm = eyeFeatureNorm(card);
    /** FrameGeometry's head-pose method for this model's inputs (card geometry) */
    this.headPoseMethod = cardHeadPoseMethod(card);
    /** the screen predict() answers on and adapt() targets are on */
    this.screen = outputScreen(card);
    const [h, w, c] = card.inputs.patch;
    this.patchShape = [h, w, c];
    const names = new Set(head.layers.map((l) => l.name));
    for (const n of card.adaptation.adapt_layers) {
      if (!names.has(n)) throw new Error(`model card: adapt layer ${n} is not in the head model (${[...names].join(', ')})`);
    }
    /** @type {NamedWeight[]} the shipped head weights (start of every adaptation) */
    this.initialHead = this.getHeadWeights();
    this.correctionOptions = cardCorrectionOptions(card);
    /** @type {import('./correction.js').OutputCorrection | null} applied after the head (set by adapt / setHeadWeights) */
    this.correction = null;
    /** true once adapt() or setHeadWeights() gave a personalised head */
    this.personalised = false;
    /** @type {OnnxEncoder | null} the onnxruntime-web encoder embedAsync() uses (set by load) */
    this.onnxEncoder = null;
    /** @type {{runtime: 'tfjs' | 'onnx', threads: number, reason: string, tfjsGraph: string}} which encoder embedAsync() runs, and why (tfjsGraph: how embed() runs TF.js) */
    this.encoderInfo = { runtime: 'tfjs', threads: 1, reason: 'TF.js encoder', tfjsGraph: this.encoderGraph };
  }

  /**
   * Load from a model directory URL (with model_card.json) or from explicit IO handlers.
   *
   * The encoder runtime of embedAsync() (the TF.js encoder is always loaded: embed() and the fallback):
   * `encoderRuntime` 'tfjs'; 'onnx' (onnxruntime-web on the card's files.encoder_onnx; an error if it
   * cannot start); or 'auto' (default): onnx with threads where they can help (cross-origin isolated
   * and >= 6 logical cores, see onnx_encoder.js), else TF.js; if onnx fails to start, TF.js, and
   * `encoderInfo.reason` says why.
   * @param {any} tf
   * @param {{baseUrl?: string, card?: ModelCard, encoder?: any, head?: any, fetch?: typeof fetch,
   *          encoderRuntime?: 'auto' | 'tfjs' | 'onnx', onnxModel?: string | Uint8Array, ort?: any, ortBase?: string,
   *          crossOriginIsolated?: boolean, hardwareConcurrency?: number, fuseEncoder?: boolean}} src
   *   baseUrl: directory URL ending in '/'; or card + encoder + head (URLs or tf.io.IOHandlers) and
   *   onnxModel (URL or bytes); ort: the onnxruntime-web module (else imported from ortBase,
   *   default /vendor/onnxruntime-web/); crossOriginIsolated / hardwareConcurrency: default this context's;
   *   fuseEncoder, planHead: see the constructor
   */
  static async load(tf, src) {
    let { card, encoder, head, onnxModel } = src;
    const f = src.fetch ?? globalThis.fetch;
    if (src.baseUrl) {
      const base = src.baseUrl.endsWith('/') ? src.baseUrl : `${src.baseUrl}/`;
      const res = await f(`${base}model_card.json`);
      if (!res.ok) throw new Error(`no BlazeGaze model at ${base}: model_card.json answered HTTP ${res.status}`);
      card = checkCard(await res.json());
      encoder = `${base}${card.files.encoder}`;
      head = `${base}${card.files.head}`;
      if (card.files.encoder_onnx) onnxModel = `${base}${card.files.encoder_onnx}`;
    }
    checkCard(card);
    const choice = chooseEncoderRuntime({
      requested: src.encoderRuntime ?? 'auto',
      hasOnnxModel: Boolean(onnxModel),
      crossOriginIsolated: src.crossOriginIsolated ?? Boolean(globalThis.crossOriginIsolated),
      hardwareConcurrency: src.hardwareConcurrency ?? globalThis.navigator?.hardwareConcurrency ?? 1,
    });
    const enc = await tf.loadLayersModel(encoder);
    const hd = await tf.loadLayersModel(head);
    const model = new GazeModel(tf, /** @type {ModelCard} */ (card), enc, hd, { fuseEncoder: src.fuseEncoder ?? true, planHead: src.planHead ?? true });
    if (choice.runtime === 'onnx') {
      try {
        const ort = src.ort ?? (await importOrt(src.ortBase ?? DEFAULT_ORT_BASE));
        let bytes = onnxModel;
        if (typeof bytes === 'string') {
          const res = await f(bytes);
          if (!res.ok) throw new Error(`${bytes} answered HTTP ${res.status}`);
          bytes = new Uint8Array(await res.arrayBuffer());
        }
        model.onnxEncoder = await OnnxEncoder.create(ort, bytes, { patchShape: model.patchShape, threads: choice.threads });
        model.encoderInfo = { runtime: 'onnx', threads: model.onnxEncoder.threads, reason: choice.reason, tfjsGraph: model.encoderGraph };
      } catch (e) {
        if (src.encoderRuntime === 'onnx') {
          model.dispose();
          throw new Error(`ONNX encoder did not start: ${/** @type {Error} */ (e).message}`, { cause: e });
        }
        model.encoderInfo = { runtime: 'tfjs', threads: 1, reason: `auto: the ONNX encoder did not start (${/** @type {Error} */ (e).message}); TF.js`, tfjsGraph: model.encoderGraph };
      }
    } else {
      model.encoderInfo = { ...choice, tfjsGraph: model.encoderGraph };
    }
    return model;
  }

  /**
   * Embedding of one eye patch.
   * @param {Uint8Array | Uint8ClampedArray} patch  H x W x 3 RGB uint8
   * @returns {Float32Array}
   */
  /**
   * This model's head input for one frame (poseVector with the card's scales).
   * @param {number[][]} R @param {ArrayLike<number>} faceOriginCm @param {ArrayLike<number> | null} [eyeFeatures]
   * @returns {Float32Array}
   */
  headInput(R, faceOriginCm, eyeFeatures = null) {
    return poseVector(R, faceOriginCm, this.poseScaleCm, eyeFeatures, this.eyeNorm);
  }

  embed(patch) {
    const tf = this.tf;
    const [h, w, c] = this.patchShape;
    if (patch.length !== h * w * c) throw new RangeError(`eye patch has ${patch.length} values, expected ${h * w * c}`);
    // uint8 / 255 in one pass into a reused buffer (the tensor copies it): the same floats as
    // tf.div on the wasm backend, without a typed-array copy and a full-size kernel per frame
    if (!this._embedIn || this._embedIn.length !== patch.length) this._embedIn = new Float32Array(patch.length);
    const f = this._embedIn;
    for (let i = 0; i < f.length; i++) f[i] = patch[i] / 255;
    return tf.tidy(() => /** @type {Float32Array} */ (this.encoderPredict(tf.tensor4d(f, [1, h, w, c])).dataSync().slice()));
  }

  /**
   * Embedding of one eye patch on the encoder runtime chosen at load (`encoderInfo`): onnxruntime-web
   * when it runs, else the TF.js encoder (same answer as embed() within float rounding).
   * @param {Uint8Array | Uint8ClampedArray} patch  H x W x 3 RGB uint8
   * @returns {Promise<Float32Array>}
   */
  async embedAsync(patch) {
    return this.onnxEncoder ? this.onnxEncoder.embed(patch) : this.embed(patch);
  }

  /** Point of gaze from the current head. @param {Float32Array} embedding @param {Float32Array} pose @returns {[number, number]} */
  predict(embedding, pose) {
    /** @type {[number, number]} */
    let p;
    if (this.headRuntime.runtime === 'js') {
      this._headPlan ??= /** @type {import('./head_plan.js').HeadPlan} */ (headPlan(this.head).plan);
      p = this._headPlan.predict(embedding, pose);
    } else {
      const tf = this.tf;
      const out = tf.tidy(() => this.head.predict([tf.tensor2d(embedding, [1, embedding.length]), tf.tensor2d(pose, [1, pose.length])]).dataSync());
      p = [out[0], out[1]];
    }
    if (!this.correction) return p;
    return applyOutputCorrection(this.correction, p, embedding, this.correction.fade ? headPoseOfInput(pose, this.poseScaleCm) : null);
  }

  /** @returns {NamedWeight[]} copies of the head weights, in layer order */
  getHeadWeights() {
    return this.head.weights.map((w) => ({ name: w.originalName ?? w.name, shape: w.shape.slice(), data: Float32Array.from(w.read().dataSync()) }));
  }

  /**
   * Replace the head weights (e.g. restored from IndexedDB); shapes must match.
   * @param {NamedWeight[]} weights @param {boolean} [personalised]
   * @param {import('./correction.js').OutputCorrection | null} [correction]  saved with the weights
   */
  setHeadWeights(weights, personalised = true, correction = null) {
    const cur = this.head.weights;
    if (!Array.isArray(weights) || weights.length !== cur.length) {
      throw new Error(`head weights: expected ${cur.length} arrays, got ${weights?.length}`);
    }
    const tf = this.tf;
    const tensors = weights.map((w, i) => {
      if (w.shape.join('x') !== cur[i].shape.join('x')) throw new Error(`head weight ${i} has shape ${w.shape}, expected ${cur[i].shape}`);
      return tf.tensor(w.data, w.shape);
    });
    const corr = checkCorrection(correction);
    this.head.setWeights(tensors);
    this._headPlan = null; // new weights: predict() plans them again
    tf.dispose(tensors);
    this.correction = corr;
    this.personalised = personalised;
  }

  /** Back to the shipped head (uncalibrated). */
  resetHead() {
    this.setHeadWeights(this.initialHead, false);
  }

  /**
   * Personalise: the card's procedure from the shipped head weights on all samples in one batch.
   * @param {AdaptSample[]} samples
   * @returns {AdaptResult}
   */
  adapt(samples) {
    if (!samples.length) throw new Error('adapt: no calibration samples');
    const tf = this.tf;
    const a = this.card.adaptation;
    const t0 = Date.now();
    this.setHeadWeights(this.initialHead, false);
    const n = samples.length;
    const embDim = samples[0].embedding.length;
    const embData = new Float32Array(n * embDim);
    const poseData = new Float32Array(n * 12);
    const tgtData = new Float32Array(n * 2);
    samples.forEach((s, i) => {
      embData.set(s.embedding, i * embDim);
      poseData.set(s.pose, i * 12);
      tgtData.set(s.target, i * 2);
    });
    const emb = tf.tensor2d(embData, [n, embDim]);
    const pose = tf.tensor2d(poseData, [n, 12]);
    const target = tf.tensor2d(tgtData, [n, 2]);
    const adaptNames = new Set(a.adapt_layers);
    const varList = this.head.layers.filter((l) => adaptNames.has(l.name)).flatMap((l) => l.trainableWeights.map((w) => w.read()));
    const loss = () => tf.tidy(() => tf.mean(tf.sum(tf.square(tf.sub(this.head.apply([emb, pose], { training: true }), target)), -1)));
    const opt = tf.train.sgd(a.learning_rate);
    let startLoss, finalLoss;
    try {
      startLoss = tf.tidy(() => loss().dataSync()[0]);
      for (let i = 0; i < a.steps; i++) opt.minimize(loss, false, varList);
      this._headPlan = null; // the steps changed the weights
      finalLoss = tf.tidy(() => loss().dataSync()[0]);
      if (this.correctionOptions) {
        const out = tf.tidy(() => this.head.predict([emb, pose]).dataSync());
        const pred = samples.map((_, i) => [out[2 * i], out[2 * i + 1]]);
        this.correction = fitOutputCorrection(pred, samples.map((s) => s.target), this.correctionOptions, samples.map((s) => s.embedding),
          samples.map((s) => headPoseOfInput(s.pose, this.poseScaleCm)));
      }
    } finally {
      opt.dispose();
      tf.dispose([emb, pose, target]);
    }
    this.personalised = true;
    return { samples: n, steps: a.steps, learningRate: a.learning_rate, startLoss, finalLoss, ms: Date.now() - t0, correction: this.correction };
  }

  dispose() {
    this.encoder.dispose();
    this.head.dispose();
    this.onnxEncoder?.dispose().catch(() => {});
    this.onnxEncoder = null;
  }
}
