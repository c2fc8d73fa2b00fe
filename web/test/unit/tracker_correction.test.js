// Output correction (src/tracker/correction.js) against the Python twin's shared vectors
// (tests/golden/correction_vectors.json), and GazeModel.adapt() ending at the correction Python
// states for the parity fixture's adapted head; saved/restored with the head weights.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import * as tf from '@tensorflow/tfjs';
import { applyOutputCorrection, applyResponseMap, cardCorrectionOptions, checkCorrection, fitOutputCorrection, parseResponseMap, READOUT_MAX_SAMPLES, readoutFadeWeight, readoutSampleIndices } from '../../src/tracker/correction.js';
import { GazeModel, checkCard, headPoseOfInput, poseVector } from '../../src/tracker/gaze_model.js';
import { diskModelHandler } from './golden.js';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..', '..');
const golden = JSON.parse(fs.readFileSync(path.join(root, 'tests', 'golden', 'correction_vectors.json'), 'utf8'));
const parity = path.join(root, 'tests', 'blazegaze', 'fixtures', 'parity');
const fixture = JSON.parse(fs.readFileSync(path.join(parity, 'fixture.json'), 'utf8'));

function close(a, b, tol, what) {
  a.forEach((v, i) => assert.ok(Math.abs(v - b[i]) <= tol, `${what}[${i}]: ${v} vs ${b[i]}`));
}

test('the embedding readout matches Python on every shared case', () => {
  assert.ok(golden.embedding_cases.length >= 3);
  assert.ok(golden.embedding_cases.some((c) => c.pred.length > READOUT_MAX_SAMPLES), 'a case past the sample cap');
  assert.deepEqual(readoutSampleIndices(1000).slice(0, 4), [0, 2, 5, 8]);
  for (const c of golden.embedding_cases) {
    const opts = cardCorrectionOptions({ adaptation: { output_correction: { gain_ridge: c.gain_ridge, offset_ridge: c.offset_ridge, embedding_ridge: c.embedding_ridge, embedding_variance_floor: c.embedding_variance_floor } } });
    assert.equal(opts.embeddingVarianceFloor, c.embedding_variance_floor);
    const got = fitOutputCorrection(c.pred, c.target, opts, c.embeddings);
    const want = c.correction.readout;
    const scale = Math.max(...want.weights.map(Math.abs), 1e-12);
    Array.from(got.readout.weights).forEach((v, i) => assert.ok(Math.abs(v - want.weights[i]) <= 1e-8 * scale, `weights[${i}]: ${v} vs ${want.weights[i]}`));
    close(Array.from(got.readout.mean), want.mean, 1e-10, 'mean');
    close(got.readout.offset, want.offset, 1e-10, 'offset');
    c.query.forEach((q, i) => close(applyOutputCorrection(got, q, c.query_embeddings[i]), c.corrected[i], 1e-8, 'corrected'));
    assert.throws(() => applyOutputCorrection(got, c.query[0]), /embedding/);
    // stored and restored (IndexedDB, worker messages): same answers
    const back = checkCorrection(structuredClone(got));
    c.query.forEach((q, i) => close(applyOutputCorrection(back, q, c.query_embeddings[i]), c.corrected[i], 1e-8, 'restored'));
  }
  assert.throws(() => checkCorrection({ meanP: [0, 0], gain: [0, 0], offset: [0, 0], readout: { mean: [1, 2], weights: [1], offset: [0, 0] } }), /readout/);
  assert.throws(() => cardCorrectionOptions({ adaptation: { output_correction: { gain_ridge: 0, offset_ridge: 0, embedding_ridge: -1 } } }), /embedding_ridge/);
  assert.throws(() => cardCorrectionOptions({ adaptation: { output_correction: { gain_ridge: 0, offset_ridge: 0, embedding_ridge: 8, embedding_variance_floor: -1 } } }), /embedding_variance_floor/);
  assert.equal(cardCorrectionOptions({ adaptation: { output_correction: { gain_ridge: 0, offset_ridge: 0 } } }).embeddingVarianceFloor, 0);
});

test('the readout\'s head-movement penalty matches Python on every shared case', () => {
  assert.ok(golden.pose_cases.length >= 3);
  for (const c of golden.pose_cases) {
    const opts = cardCorrectionOptions({ adaptation: { output_correction: {
      gain_ridge: c.gain_ridge, offset_ridge: c.offset_ridge, embedding_ridge: c.embedding_ridge,
      embedding_pose_weight: c.embedding_pose_weight, embedding_pose_subspace: c.embedding_pose_subspace } } });
    assert.equal(opts.embeddingPoseWeight, c.embedding_pose_weight);
    assert.equal(opts.embeddingPoseSubspace.rank, c.embedding_pose_subspace.variances.length);
    const got = fitOutputCorrection(c.pred, c.target, opts, c.embeddings);
    const want = c.correction.readout;
    const scale = Math.max(...want.weights.map(Math.abs), 1e-12);
    Array.from(got.readout.weights).forEach((v, i) => assert.ok(Math.abs(v - want.weights[i]) <= 1e-9 * scale, `weights[${i}]: ${v} vs ${want.weights[i]}`));
    c.query.forEach((q, i) => close(applyOutputCorrection(got, q, c.query_embeddings[i]), c.corrected[i], 1e-9, 'corrected'));
    // without the penalty the same fit is another readout
    const plain = fitOutputCorrection(c.pred, c.target, { ...opts, embeddingPoseWeight: 0 }, c.embeddings);
    assert.ok(Array.from(plain.readout.weights).some((v, i) => Math.abs(v - want.weights[i]) > 1e-3 * scale), 'the penalty changes the readout');
  }
  const oc = golden.pose_cases[0];
  const base = { gain_ridge: 0.003, offset_ridge: 0, embedding_ridge: 8, embedding_pose_weight: 1, embedding_pose_subspace: oc.embedding_pose_subspace };
  for (const bad of [{ ...base, embedding_pose_weight: -1 }, { ...base, embedding_pose_subspace: null }, { ...base, embedding_ridge: null },
    { ...base, embedding_pose_subspace: { basis: [[1, 0], [1, 0]], variances: [1, 1] } }, { ...base, embedding_pose_subspace: { basis: [[1, 0]], variances: [1, 1] } }]) {
    assert.throws(() => cardCorrectionOptions({ adaptation: { output_correction: bad } }), /output_correction|pose subspace/);
  }
});

test('the readout fade matches Python on every shared case', () => {
  assert.ok(golden.fade_cases.length >= 2);
  for (const c of golden.fade_cases) {
    const opts = cardCorrectionOptions({ adaptation: { output_correction: {
      gain_ridge: c.gain_ridge, offset_ridge: c.offset_ridge, embedding_ridge: c.embedding_ridge, embedding_readout_fade: c.embedding_readout_fade } } });
    assert.deepEqual(opts.readoutFade, [c.embedding_readout_fade.translation_cm, c.embedding_readout_fade.rotation_deg]);
    const got = fitOutputCorrection(c.pred, c.target, opts, c.embeddings, c.head_poses);
    close(got.fade.anchor, c.correction.fade.anchor, 1e-12, 'anchor');
    c.query_heads.forEach((h, i) => assert.ok(Math.abs(readoutFadeWeight(got.fade, h) - c.weights[i]) <= 1e-12, `weight ${i}`));
    c.query.forEach((q, i) => close(applyOutputCorrection(got, q, c.query_embeddings[i], c.query_heads[i]), c.corrected[i], 1e-9, 'corrected'));
    assert.throws(() => applyOutputCorrection(got, c.query[0], c.query_embeddings[0]), /head pose/);
    assert.throws(() => fitOutputCorrection(c.pred, c.target, opts, c.embeddings), /head poses/);
    // a stored correction keeps its fade
    const back = checkCorrection(structuredClone(got));
    close(applyOutputCorrection(back, c.query[1], c.query_embeddings[1], c.query_heads[1]), c.corrected[1], 1e-9, 'restored');
  }
  const base = { gain_ridge: 0.003, offset_ridge: 0, embedding_ridge: 8 };
  for (const bad of [{ ...base, embedding_readout_fade: { translation_cm: 0, rotation_deg: 5 } }, { ...base, embedding_readout_fade: { translation_cm: 3 } },
    { ...base, embedding_readout_fade: 3 }, { gain_ridge: 0.003, offset_ridge: 0, embedding_readout_fade: { translation_cm: 3, rotation_deg: 5 } }]) {
    assert.throws(() => cardCorrectionOptions({ adaptation: { output_correction: bad } }), /embedding_readout_fade/);
  }
});

test('headPoseOfInput reads the face origin and the Euler angles out of the head input', () => {
  const [y, p, r] = [12, -7, 3].map((d) => (d * Math.PI) / 180);
  const Ry = [[Math.cos(y), 0, Math.sin(y)], [0, 1, 0], [-Math.sin(y), 0, Math.cos(y)]];
  const Rx = [[1, 0, 0], [0, Math.cos(p), -Math.sin(p)], [0, Math.sin(p), Math.cos(p)]];
  const Rz = [[Math.cos(r), -Math.sin(r), 0], [Math.sin(r), Math.cos(r), 0], [0, 0, 1]];
  const mul = (A, B) => A.map((row) => B[0].map((_, j) => row.reduce((s, v, k) => s + v * B[k][j], 0)));
  const h = headPoseOfInput(poseVector(mul(mul(Ry, Rx), Rz), [2, -1, 55], 50), 50);
  close(h, [2, -1, 55, 12, -7, 3], 1e-4, 'head pose'); // poseVector is float32
});

test('the response map matches Python on every shared case', () => {
  assert.ok(golden.response_cases.length >= 3);
  for (const c of golden.response_cases) {
    const oc = { gain_ridge: c.gain_ridge, offset_ridge: c.offset_ridge, response_map: c.response_map };
    if (c.embedding_ridge !== null) oc.embedding_ridge = c.embedding_ridge;
    const opts = cardCorrectionOptions({ adaptation: { output_correction: oc } });
    c.query.forEach((q, i) => close(applyResponseMap(opts.responseMap, q), c.mapped[i], 1e-12, 'mapped'));
    const got = fitOutputCorrection(c.pred, c.target, opts, c.embeddings);
    close(got.gain, c.correction.gain, 1e-10, 'gain');
    close(got.offset, c.correction.offset, 1e-10, 'offset');
    c.query.forEach((q, i) => close(applyOutputCorrection(got, q, c.query_embeddings?.[i] ?? null), c.corrected[i], 1e-8, 'corrected'));
    const back = checkCorrection(structuredClone(got));
    c.query.forEach((q, i) => close(applyOutputCorrection(back, q, c.query_embeddings?.[i] ?? null), c.corrected[i], 1e-8, 'restored'));
  }
  for (const bad of [{ x: { pred: [0, 0], target: [0, 1] }, y: { pred: [0, 1], target: [0, 1] } }, { x: { pred: [0], target: [0] }, y: { pred: [0, 1], target: [0, 1] } },
    { x: { pred: [0, NaN], target: [0, 1] }, y: { pred: [0, 1], target: [0, 1] } }, { x: { pred: [0, 1], target: [0, 1] } }]) {
    assert.throws(() => parseResponseMap(bad), /response map/);
    assert.throws(() => cardCorrectionOptions({ adaptation: { output_correction: { gain_ridge: 0, offset_ridge: 0, response_map: bad } } }), /response map/);
  }
});

test('fit and apply match Python on every shared case', () => {
  for (const c of golden.cases) {
    const got = fitOutputCorrection(c.pred, c.target, { gainRidge: c.gain_ridge, offsetRidge: c.offset_ridge });
    close(got.meanP, c.correction.mean_p, 1e-12, 'meanP');
    close(got.gain, c.correction.gain, 1e-12, 'gain');
    close(got.offset, c.correction.offset, 1e-12, 'offset');
    c.query.forEach((q, i) => close(applyOutputCorrection(got, q), c.corrected[i], 1e-12, 'corrected'));
  }
});

test('card options and stored corrections are checked', () => {
  assert.equal(cardCorrectionOptions({ adaptation: {} }), null);
  assert.deepEqual(cardCorrectionOptions({ adaptation: { output_correction: { gain_ridge: 0.01, offset_ridge: 0 } } }), { gainRidge: 0.01, offsetRidge: 0, embeddingRidge: null, embeddingVarianceFloor: 0 });
  assert.throws(() => cardCorrectionOptions({ adaptation: { output_correction: { gain_ridge: -1, offset_ridge: 0 } } }), /output_correction/);
  assert.throws(() => cardCorrectionOptions({ adaptation: { output_correction: { offset_ridge: 0 } } }), /output_correction/);
  assert.equal(checkCorrection(null), null);
  assert.throws(() => checkCorrection({ meanP: [0, 0], gain: [0], offset: [0, 0] }), /bad output correction/);
  assert.throws(() => fitOutputCorrection([], [], { gainRidge: 0, offsetRidge: 0 }), /non-empty/);
});

const diskHandler = (dir) => diskModelHandler(tf, dir);

test('adapt() with the card correction ends at the Python correction; save/restore keeps it', async () => {
  await tf.setBackend('cpu');
  const pc = golden.cases[golden.parity_case];
  const card = {
    name: 'parity fixture', format: 'webeyetrack-model-card/1', test_fixture: true,
    files: { encoder: 'encoder/model.json', head: 'head/model.json' },
    inputs: { patch: [128, 512, 3], head_pose: [12] }, embedding_dim: fixture.adaptation.embedding[0].length,
    adaptation: { ...fixture.adaptation, output_correction: { gain_ridge: pc.gain_ridge, offset_ridge: pc.offset_ridge } },
  };
  checkCard(card);
  assert.throws(() => checkCard({ ...card, adaptation: { ...card.adaptation, output_correction: { gain_ridge: 'x', offset_ridge: 0 } } }), /output_correction/);
  const m = await GazeModel.load(tf, { card, encoder: diskHandler(path.join(parity, 'model', 'encoder')), head: diskHandler(path.join(parity, 'model', 'head')) });
  const a = fixture.adaptation;
  const samples = a.embedding.map((e, i) => ({ embedding: Float32Array.from(e), pose: Float32Array.from(a.head_pose[i]), target: a.target[i] }));
  const r = m.adapt(samples);
  close(r.correction.meanP, pc.correction.mean_p, 2e-6, 'meanP');
  close(r.correction.gain, pc.correction.gain, 2e-5, 'gain');
  close(r.correction.offset, pc.correction.offset, 2e-6, 'offset');
  const p0 = m.predict(samples[0].embedding, samples[0].pose);
  const pyCorr = { meanP: pc.correction.mean_p, gain: pc.correction.gain, offset: pc.correction.offset };
  close(p0, applyOutputCorrection(pyCorr, a.final_pred[0]), 2e-5, 'corrected answer');
  // what the tracker saves (weights + correction) restores the same answers
  const saved = structuredClone({ weights: m.getHeadWeights(), correction: m.correction });
  m.resetHead();
  assert.equal(m.correction, null);
  const p1 = m.predict(samples[0].embedding, samples[0].pose);
  assert.ok(Math.hypot(p1[0] - p0[0], p1[1] - p0[1]) > 1e-3, 'the shipped head answers differently');
  m.setHeadWeights(saved.weights, true, saved.correction);
  close(m.predict(samples[0].embedding, samples[0].pose), p0, 1e-6, 'restored');
  m.dispose();
});

test('adapt() with a readout fade anchors it at the calibration head pose; predict() reads the frame\'s pose', async () => {
  await tf.setBackend('cpu');
  const a = fixture.adaptation;
  const card = {
    name: 'parity fixture', format: 'webeyetrack-model-card/1', test_fixture: true,
    files: { encoder: 'encoder/model.json', head: 'head/model.json' },
    inputs: { patch: [128, 512, 3], head_pose: [12] }, embedding_dim: a.embedding[0].length,
    adaptation: { ...a, output_correction: { gain_ridge: 0.003, offset_ridge: 0, embedding_ridge: 8, embedding_readout_fade: { translation_cm: 3, rotation_deg: 5 } } },
  };
  const m = await GazeModel.load(tf, { card, encoder: diskHandler(path.join(parity, 'model', 'encoder')), head: diskHandler(path.join(parity, 'model', 'head')) });
  const samples = a.embedding.map((e, i) => ({ embedding: Float32Array.from(e), pose: Float32Array.from(a.head_pose[i]), target: a.target[i] }));
  m.adapt(samples);
  const heads = samples.map((s) => headPoseOfInput(s.pose, m.poseScaleCm));
  close(m.correction.fade.anchor, heads[0].map((_, k) => heads.reduce((s, h) => s + h[k], 0) / heads.length), 1e-9, 'anchor');
  // 30 cm farther than calibration: the readout has faded away, only the gain and offset act
  const far = Float32Array.from(samples[0].pose);
  far[11] += 30 / m.poseScaleCm;
  const corr = m.correction;
  m.correction = null;
  const raw = m.predict(samples[0].embedding, far);
  m.correction = corr;
  close(m.predict(samples[0].embedding, far), applyOutputCorrection({ meanP: corr.meanP, gain: corr.gain, offset: corr.offset }, raw), 1e-9, 'far');
  // with scales too wide to fade anything the same readout does act (the check above is not vacuous;
  // the fixture's head inputs are random, so even its own samples lie far from their mean pose)
  m.correction = { ...corr, fade: { ...corr.fade, translationCm: 1e6, rotationDeg: 1e6 } };
  const plain = applyOutputCorrection({ meanP: corr.meanP, gain: corr.gain, offset: corr.offset }, raw);
  const wide = m.predict(samples[0].embedding, far);
  assert.ok(Math.hypot(wide[0] - plain[0], wide[1] - plain[1]) > 1e-4, 'the readout acts when nothing fades it');
  m.dispose();
});
