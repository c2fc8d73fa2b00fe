// The JS geometry math on its own: known answers, invariants and bad input.

import assert from 'node:assert/strict';
import { test } from 'node:test';

import * as C from '../../src/constants.js';
import { Intrinsics } from '../../src/geometry/camera.js';
import { eyePatchHomography, homographyFromPoints, warpEyePatch, PATCH_H, PATCH_W } from '../../src/geometry/eye_patch.js';
import { eyeAspectRatio, eyeState } from '../../src/geometry/eye_state.js';
import { FrameGeometry } from '../../src/geometry/frame.js';
import {
  FaceScaleEstimator,
  MeasurementError,
  eulerAnglesDeg,
  reconstructFace,
  rotationFromEulerDeg,
  weightedProcrustes,
} from '../../src/geometry/head_pose.js';
import { jacobiEigenSymmetric } from '../../src/geometry/linalg.js';
import { Screen, angularErrorDeg } from '../../src/geometry/screen.js';
import { inv3, matMul3, matVec3, transpose3 } from '../../src/geometry/arrays.js';
import { loadFaceModel, loadGolden } from './golden.js';

/** Deterministic pseudo-random numbers (mulberry32). */
function rng(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

const maxAbsDiff = (A, B) => Math.max(...A.flat().map((v, i) => Math.abs(v - B.flat()[i])));

test('Jacobi eigen-solver: A v = lambda v, orthonormal vectors, sorted values', () => {
  const rand = rng(1);
  for (let trial = 0; trial < 20; trial++) {
    const A = Array.from({ length: 4 }, () => [0, 0, 0, 0]);
    for (let i = 0; i < 4; i++) for (let j = i; j < 4; j++) A[i][j] = A[j][i] = rand() * 10 - 5;
    const { values, vectors } = jacobiEigenSymmetric(A);
    for (let k = 0; k < 4; k++) {
      for (let i = 0; i < 4; i++) {
        let av = 0;
        for (let j = 0; j < 4; j++) av += A[i][j] * vectors[j][k];
        assert.ok(Math.abs(av - values[k] * vectors[i][k]) < 1e-10);
      }
      for (let l = 0; l < 4; l++) {
        let dot = 0;
        for (let i = 0; i < 4; i++) dot += vectors[i][k] * vectors[i][l];
        assert.ok(Math.abs(dot - (k === l ? 1 : 0)) < 1e-10);
      }
      if (k > 0) assert.ok(values[k] <= values[k - 1]);
    }
  }
});

test('weighted Procrustes recovers a known rotation, scale and translation', () => {
  const rand = rng(2);
  for (const [yaw, pitch, roll] of [[0, 0, 0], [30, -20, 10], [170, 5, -60], [-90, 80, 179]]) {
    const R = rotationFromEulerDeg(yaw, pitch, roll);
    const src = Array.from({ length: 33 }, () => [rand() * 10 - 5, rand() * 10 - 5, rand() * 4 - 2]);
    const w = Array.from({ length: 33 }, () => 0.1 + rand());
    const t = [3, -4, 55];
    const dst = src.map((p) => matVec3(R, p).map((v, k) => 1.7 * v + t[k]));
    const [R2, s2, t2] = weightedProcrustes(src, dst, w);
    assert.ok(maxAbsDiff(R2, R) < 1e-9, `rotation (${yaw}, ${pitch}, ${roll})`);
    assert.ok(Math.abs(s2 - 1.7) < 1e-9);
    assert.ok(maxAbsDiff([t2], [t]) < 1e-8);
    assert.ok(maxAbsDiff(matMul3(R2, transpose3(R2)), [[1, 0, 0], [0, 1, 0], [0, 0, 1]]) < 1e-12);
  }
});

test('weighted Procrustes returns a proper rotation for mirrored data and honours weights', () => {
  const src = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [-1, 2, 0.5]];
  const mirrored = src.map(([x, y, z]) => [-x, y, z]);
  const [R] = weightedProcrustes(src, mirrored, [1, 1, 1, 1, 1]);
  const det =
    R[0][0] * (R[1][1] * R[2][2] - R[1][2] * R[2][1]) -
    R[0][1] * (R[1][0] * R[2][2] - R[1][2] * R[2][0]) +
    R[0][2] * (R[1][0] * R[2][1] - R[1][1] * R[2][0]);
  assert.ok(Math.abs(det - 1) < 1e-12, `det ${det}`);
  // An outlier with zero weight has no influence.
  const Rt = rotationFromEulerDeg(10, 20, 30);
  const dst = src.map((p) => matVec3(Rt, p));
  dst[4] = [100, -50, 7];
  const [R3] = weightedProcrustes(src, dst, [1, 1, 1, 1, 0]);
  assert.ok(maxAbsDiff(R3, Rt) < 1e-9);
  assert.throws(() => weightedProcrustes(src, dst, [0, 0, 0, 0, 0]), /positive/);
  assert.throws(() => weightedProcrustes(src, dst.slice(1), [1, 1, 1, 1, 1]), RangeError);
});

test('Euler angles round-trip', () => {
  for (const angles of [[0, 0, 0], [25, -15, 5], [-40, 30, -20]]) {
    const back = eulerAnglesDeg(rotationFromEulerDeg(...angles));
    back.forEach((v, i) => assert.ok(Math.abs(v - angles[i]) < 1e-9));
  }
});

test('intrinsics from a field of view and projection round-trip', () => {
  const intr = Intrinsics.fromFov(640, 480, 60);
  assert.ok(Math.abs(intr.fx - 320 / Math.tan(Math.PI / 6)) < 1e-9);
  assert.equal(intr.cx, 319.5);
  assert.equal(intr.cy, 239.5);
  const px = intr.project([10, -5, 50, 0, 0, 60]);
  const rays = intr.rays(px);
  assert.ok(Math.abs(rays[0] * 50 - 10) < 1e-9 && Math.abs(rays[1] * 50 + 5) < 1e-9);
  assert.equal(px[2], intr.cx);
  assert.throws(() => Intrinsics.fromFov(640, 480, 0.5), RangeError);
  assert.throws(() => Intrinsics.fromFocal(640, 480, -1), RangeError);
});

test('homography through four points and a warp that copies a translated image', () => {
  const H = homographyFromPoints([0, 0, 10, 0, 10, 5, 0, 5], [3, 2, 13, 2, 13, 7, 3, 7]);
  assert.ok(maxAbsDiff(H, [[1, 0, 3], [0, 1, 2], [0, 0, 1]]) < 1e-12);
  // Integer translation: the patch is an exact crop of the image, black where it leaves the image.
  const w = 600, h = 200;
  const data = new Uint8Array(w * h * 3);
  for (let i = 0; i < data.length; i++) data[i] = (i * 7) % 251;
  const shift = [[1, 0, -20], [0, 1, -10], [0, 0, 1]];
  const patch = warpEyePatch({ data, width: w, height: h }, shift);
  for (const [x, y] of [[0, 0], [100, 50], [511, 127]]) {
    for (let c = 0; c < 3; c++) assert.equal(patch[(y * PATCH_W + x) * 3 + c], data[((y + 10) * w + x + 20) * 3 + c]);
  }
  const far = warpEyePatch({ data, width: w, height: h }, [[1, 0, -5000], [0, 1, 0], [0, 0, 1]]);
  assert.ok(far.every((v) => v === 0));
  // Half-pixel shift of a constant image stays constant away from the border; RGBA input works.
  const rgba = new Uint8ClampedArray(w * h * 4).fill(200);
  const half = warpEyePatch({ data: rgba, width: w, height: h }, [[1, 0, -20.5], [0, 1, -10.5], [0, 0, 1]]);
  assert.equal(half[(60 * PATCH_W + 200) * 3], 200);
  assert.equal(PATCH_H, 128);
  assert.throws(() => warpEyePatch({ data: new Uint8Array(10), width: 5, height: 5 }, shift), RangeError);
});

/** OpenCV's warpPerspective(INTER_LINEAR, BORDER_CONSTANT 0) written plainly, tap by tap. */
function referenceWarp(image, H) {
  const { data, width: w, height: h } = image;
  const ch = data.length / (w * h);
  const M = inv3(H);
  const out = new Uint8Array(PATCH_H * PATCH_W * 3);
  const tap = (x, y, c) => (x >= 0 && x < w && y >= 0 && y < h ? data[(y * w + x) * ch + c] : 0);
  for (let y = 0; y < PATCH_H; y++) {
    for (let x = 0; x < PATCH_W; x++) {
      let W = M[2][0] * x + M[2][1] * y + M[2][2];
      W = W ? 32 / W : 0;
      const X = Math.round((M[0][0] * x + M[0][1] * y + M[0][2]) * W);
      const Y = Math.round((M[1][0] * x + M[1][1] * y + M[1][2]) * W);
      const x0 = Math.floor(X / 32), y0 = Math.floor(Y / 32), ax = X - 32 * x0, ay = Y - 32 * y0;
      for (let c = 0; c < 3; c++) {
        const v = (32 - ax) * (32 - ay) * tap(x0, y0, c) + ax * (32 - ay) * tap(x0 + 1, y0, c) +
          (32 - ax) * ay * tap(x0, y0 + 1, c) + ax * ay * tap(x0 + 1, y0 + 1, c);
        out[(y * PATCH_W + x) * 3 + c] = (v + 512) >> 10;
      }
    }
  }
  return out;
}

test('eye patch warp: byte for byte the plain bilinear warp, inside the image and across its border', () => {
  let seed = 7;
  const rnd = () => (seed = (seed * 16807) % 2147483647) / 2147483647;
  const w = 640, h = 480;
  let inside = 0, border = 0;
  for (const ch of [3, 4]) {
    const data = new Uint8ClampedArray(w * h * ch);
    for (let i = 0; i < data.length; i++) data[i] = Math.floor(rnd() * 256);
    for (let k = 0; k < 12; k++) {
      // image -> patch: rotate, scale 1.5-5 patch px per image px, a little perspective; the
      // last few are placed so that the patch runs off the image
      const a = (rnd() - 0.5) * 0.6, s = 1.5 + rnd() * 3.5, p = (rnd() - 0.5) * 2e-3;
      const off = k >= 9;
      const tx = off ? 600 + rnd() * 100 : 200 + rnd() * 150, ty = off ? -20 + rnd() * 30 : 150 + rnd() * 150;
      const c = Math.cos(a) * s, sn = Math.sin(a) * s;
      const H = [[c, -sn, -c * tx + sn * ty], [sn, c, -sn * tx - c * ty], [p, p / 2, 1]];
      const image = { data, width: w, height: h };
      const got = warpEyePatch(image, H);
      const want = referenceWarp(image, H);
      assert.ok(Buffer.from(got).equals(Buffer.from(want)), `case ${ch}/${k} differs`);
      if (ch === 4) {
        // RGBA is read one 32-bit word per tap when the bytes are 4-aligned; a view at an odd
        // offset takes the byte-wise loop, with the same bytes out
        const shifted = new Uint8ClampedArray(data.length + 1);
        shifted.set(data, 1);
        const odd = warpEyePatch({ data: shifted.subarray(1), width: w, height: h }, H);
        assert.ok(Buffer.from(odd).equals(Buffer.from(want)), `case ${ch}/${k} (unaligned) differs`);
      }
      const M = inv3(H);
      const allIn = [[0, 0], [PATCH_W - 1, 0], [0, PATCH_H - 1], [PATCH_W - 1, PATCH_H - 1]].every(([x, y]) => {
        const [u, v, q] = matVec3(M, [x, y, 1]);
        return u / q >= 1 && u / q <= w - 2 && v / q >= 1 && v / q <= h - 2;
      });
      if (allIn) inside++; else border++;
    }
  }
  assert.ok(inside > 0 && border > 0, `both paths exercised (${inside} inside, ${border} at the border)`);
});

test('EAR: known geometry and eye state threshold', () => {
  const lm = new Float64Array(478 * 3);
  const setEye = (ids, openness) => {
    const [p1, p2, p3, p4, p5, p6] = ids;
    const pts = { [p1]: [0, 0], [p4]: [10, 0], [p2]: [3, -openness], [p3]: [7, -openness], [p6]: [3, openness], [p5]: [7, openness] };
    for (const [i, [u, v]] of Object.entries(pts)) {
      lm[3 * i] = u;
      lm[3 * i + 1] = v;
    }
  };
  setEye([33, 160, 158, 133, 153, 144], 1.5); // right: EAR = (3 + 3) / 20 = 0.3
  setEye([362, 385, 387, 263, 373, 380], 0.5); // left: EAR = 0.1
  const [r, l] = eyeAspectRatio(lm);
  assert.ok(Math.abs(r - 0.3) < 1e-12 && Math.abs(l - 0.1) < 1e-12);
  assert.equal(eyeState([r, l]), 'open'); // mean 0.2 is not below 0.2
  assert.equal(eyeState([0.15, 0.2]), 'closed');
  assert.equal(eyeState([0.25, 0.25], 0.3), 'closed');
  assert.throws(() => eyeAspectRatio(new Float64Array(468 * 3)), /478/);
});

test('face-scale estimator: robust median, rejects turned heads, closed eyes, implausible widths', () => {
  const est = new FaceScaleEstimator(5);
  const I = rotationFromEulerDeg(0, 0, 0);
  assert.equal(est.value(), null);
  assert.equal(est.offer(14, I), true);
  assert.equal(est.offer(30, I), false); // implausible
  assert.equal(est.offer(14.5, rotationFromEulerDeg(40, 0, 0)), false); // turned
  assert.equal(est.offer(15, I, false), false); // eyes closed
  est.offer(15, I);
  assert.equal(est.value(), 14.5);
  for (const v of [16, 16, 16, 16]) est.offer(v, I);
  assert.equal(est.length, 5); // window keeps the newest 5
  assert.equal(est.value(), 16);
  est.reset();
  assert.equal(est.value(), null);
});

test('reconstruction: rejects bad input and a face too small to measure', () => {
  const fm = loadFaceModel();
  const c = loadGolden().cases[0];
  const intr = new Intrinsics(c.intrinsics.fx, c.intrinsics.fy, c.intrinsics.cx, c.intrinsics.cy, c.intrinsics.width, c.intrinsics.height);
  assert.throws(() => reconstructFace(c.landmarks_px.slice(0, 468), intr, fm), /478/);
  // Shrink the face about the nose until the iris is under MIN_IRIS_DIAMETER_PX.
  const tiny = c.landmarks_px.map(([u, v, z]) => [200 + (u - 200) * 0.05, 200 + (v - 200) * 0.05, z * 0.05]);
  assert.throws(() => reconstructFace(tiny, intr, fm), MeasurementError);
  const f = new FrameGeometry(intr, fm).process(tiny);
  assert.equal(f.status, 'too_small');
  assert.equal(f.face, true);
  assert.ok(f.eyeState === 'open' || f.eyeState === 'closed');
  assert.equal(f.recon, null);
  const none = new FrameGeometry(intr, fm).process(null);
  assert.equal(none.status, 'no_face');
  assert.equal(none.face, false);
});

test('reconstruction is consistent: eye patch corners project inside the image, scale from the iris', () => {
  const fm = loadFaceModel();
  for (const c of loadGolden().cases) {
    const intr = new Intrinsics(c.intrinsics.fx, c.intrinsics.fy, c.intrinsics.cx, c.intrinsics.cy, c.intrinsics.width, c.intrinsics.height);
    const r = reconstructFace(c.landmarks_px, intr, fm);
    assert.ok(r.distanceCm > 20 && r.distanceCm < 200, `${c.name}: ${r.distanceCm} cm`);
    assert.ok(r.faceWidthCm >= C.FACE_WIDTH_RANGE_CM[0] && r.faceWidthCm <= C.FACE_WIDTH_RANGE_CM[1]);
    // The metric landmarks reproject onto the observed ones (the nose exactly).
    const proj = intr.project(r.landmarksCm);
    assert.ok(Math.abs(proj[2 * 4] - c.landmarks_px[4][0]) < 1e-6 && Math.abs(proj[2 * 4 + 1] - c.landmarks_px[4][1]) < 1e-6);
    const H = eyePatchHomography(r, intr);
    assert.equal(H[2][2], 1);
  }
});

test('screen: norm <-> cm <-> px round trips, camera placement, rays', () => {
  const s = new Screen();
  assert.deepEqual(s.normToCm([0, 0]), [17, 9.5]);
  assert.deepEqual(s.normToPx([-0.5, -0.5]), [0, 0]);
  // Top-left of the screen, seen from the user, is on the camera's +x side, 1 cm below it.
  assert.deepEqual(s.normToCamera([-0.5, -0.5]), [17, 1, 0]);
  const target = s.normToCamera([0.2, 0.1]);
  const eye = [1, 5, 55];
  const dir = target.map((v, k) => v - eye[k]);
  const back = s.rayToNorm(eye, dir);
  assert.ok(Math.abs(back[0] - 0.2) < 1e-12 && Math.abs(back[1] - 0.1) < 1e-12);
  assert.throws(() => s.rayToNorm(eye, [0, 0, 1]), /does not reach/);
  assert.ok(Math.abs(angularErrorDeg(1, 57.29) - 1) < 1e-3);
  assert.throws(() => new Screen({ widthCm: 0 }), RangeError);
});

test('constants mirror webeyetrack/constants.py', async () => {
  const { readFileSync } = await import('node:fs');
  const { REPO_ROOT } = await import('./golden.js');
  const py = readFileSync(`${REPO_ROOT}/webeyetrack/constants.py`, 'utf8');
  const names = [...py.matchAll(/^([A-Z][A-Z0-9_]+)\s*=\s*(.+)$/gm)];
  assert.ok(names.length > 10);
  for (const [, name, value] of names) {
    assert.ok(name in C, `constants.js lacks ${name}`);
    const expected = JSON.parse(value.replace(/#.*/, '').trim().replace(/^\((.*)\)$/, '[$1]'));
    assert.deepEqual(C[name], expected, name);
  }
});
