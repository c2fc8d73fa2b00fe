// Python/JS parity of the geometry core: the JS port must reproduce the golden vectors that
// `python -m webeyetrack.geometry.golden` writes from MediaPipe landmarks on real photos.
// Tolerances come from the golden file: floats within `rel` relative (or `abs_floor` absolute
// near zero), eye-patch pixels within a mean absolute difference of `patch_mean_abs` (0..255).

import assert from 'node:assert/strict';
import { describe, test } from 'node:test';

import { eyeAspectRatio, eyeState } from '../../src/geometry/eye_state.js';
import { FrameGeometry } from '../../src/geometry/frame.js';
import { eulerAnglesDeg, reconstructFace, weightedProcrustes } from '../../src/geometry/head_pose.js';
import { Screen, screenTransform } from '../../src/geometry/screen.js';
import { intrinsicsOf, loadFaceModel, loadGolden, readRGB } from './golden.js';

const golden = loadGolden();
const faceModel = loadFaceModel();
const { rel, abs_floor: absFloor, patch_mean_abs: patchMeanAbs } = golden.tolerances;

/** Assert two (nested) arrays of numbers agree within the golden tolerances. */
function close(actual, expected, what) {
  const a = [actual].flat(3).map(Number);
  const e = [expected].flat(3).map(Number);
  assert.equal(a.length, e.length, `${what}: ${a.length} values, expected ${e.length}`);
  for (let i = 0; i < e.length; i++) {
    const err = Math.abs(a[i] - e[i]);
    const ok = err <= Math.max(rel * Math.abs(e[i]), absFloor);
    assert.ok(ok, `${what}[${i}]: ${a[i]} vs Python ${e[i]} (|diff| ${err.toExponential(2)})`);
  }
}

test('golden file holds the cases the issue asks for', () => {
  const names = golden.cases.map((c) => c.name);
  assert.ok(names.some((n) => n.startsWith('astronaut')) && names.some((n) => n.startsWith('grace_hopper')), names.join());
  assert.ok(golden.cases.length >= 4, 'original photos plus rotated/scaled variants');
  assert.ok(golden.procrustes_cases.length > 0 && golden.screen_cases.length > 0 && golden.sequence.frames.length > 1);
  assert.ok(rel <= 1e-4 && patchMeanAbs <= 1.0, 'tolerances no looser than the issue allows');
});

describe('per-frame geometry on MediaPipe landmarks', () => {
  for (const c of golden.cases) {
    test(c.name, () => {
      const e = c.expected;
      const intr = intrinsicsOf(c.intrinsics);
      const image = readRGB(c.image.file, c.image.width, c.image.height);
      const f = new FrameGeometry(intr, faceModel).process(c.landmarks_px, image, c.num_faces);
      assert.equal(f.status, 'ok', f.message);
      assert.equal(f.numFaces, c.num_faces);
      close(eyeAspectRatio(c.landmarks_px), e.ear, 'ear');
      close(f.ear, e.ear, 'features.ear');
      assert.equal(f.eyeState, e.eye_state);
      assert.equal(eyeState(f.ear), e.eye_state);
      const r = f.recon;
      close(r.irisDiameterPx, e.iris_diameter_px, 'iris_diameter_px');
      close(r.frameFaceWidthCm, e.frame_face_width_cm, 'frame_face_width_cm');
      close(r.faceWidthCm, e.face_width_cm, 'face_width_cm');
      assert.equal(r.depthIterations, e.depth_iterations, 'depth_iterations');
      close(r.R, e.R, 'R');
      close(r.tCm, e.t_cm, 't_cm');
      close(r.scale, e.scale, 'scale');
      close(r.faceOriginCm, e.face_origin_cm, 'face_origin_cm');
      close(r.eyeCentersCm.right, e.eye_centers_cm.right, 'eye_centers_cm.right');
      close(r.eyeCentersCm.left, e.eye_centers_cm.left, 'eye_centers_cm.left');
      close(eulerAnglesDeg(r.R), e.euler_deg, 'euler_deg');
      close(f.patchHomography, e.patch_homography, 'patch_homography');
      close(Array.from(f.eyeFeatures), e.eye_features, 'eye_features');
      const expectedPatch = readRGB(e.patch_file, 512, 128).data;
      assert.equal(f.eyePatch.length, expectedPatch.length);
      let sum = 0;
      for (let i = 0; i < expectedPatch.length; i++) sum += Math.abs(f.eyePatch[i] - expectedPatch[i]);
      const mad = sum / expectedPatch.length;
      assert.ok(mad < patchMeanAbs, `eye patch mean |diff| ${mad.toFixed(4)} >= ${patchMeanAbs}`);
    });
  }
});

describe("the 'perspective' head-pose method matches Python", () => {
  for (const c of golden.cases) {
    test(c.name, () => {
      const e = c.expected_perspective;
      assert.ok(e, 'golden case without expected_perspective (regenerate the golden vectors)');
      const r = reconstructFace(c.landmarks_px, intrinsicsOf(c.intrinsics), faceModel, null, 'perspective');
      close(r.frameFaceWidthCm, e.frame_face_width_cm, 'frame_face_width_cm');
      assert.equal(r.depthIterations, e.depth_iterations, 'depth_iterations');
      close(r.R, e.R, 'R');
      close(r.tCm, e.t_cm, 't_cm');
      close(r.scale, e.scale, 'scale');
      close(r.faceOriginCm, e.face_origin_cm, 'face_origin_cm');
      const viaFrame = new FrameGeometry(intrinsicsOf(c.intrinsics), faceModel, undefined, null, 'perspective').process(c.landmarks_px);
      close(viaFrame.recon.frameFaceWidthCm, e.frame_face_width_cm, 'FrameGeometry frame_face_width_cm');
    });
  }
  test('unknown methods are refused', () => {
    const c = golden.cases[0];
    assert.throws(() => reconstructFace(c.landmarks_px, intrinsicsOf(c.intrinsics), faceModel, null, 'pnp'), /head-pose method/);
    assert.throws(() => new FrameGeometry(intrinsicsOf(c.intrinsics), faceModel, undefined, null, 'pnp'), /head-pose method/);
  });
});

test('weighted Procrustes matches Python (Horn quaternion vs Umeyama SVD)', () => {
  for (const [k, c] of golden.procrustes_cases.entries()) {
    const [R, s, t] = weightedProcrustes(c.src, c.dst, c.w);
    close(R, c.R, `case ${k} R`);
    close(s, c.s, `case ${k} s`);
    close(t, c.t, `case ${k} t`);
  }
});

test('screen geometry matches Python', () => {
  for (const c of golden.screen_cases) {
    const d = c.screen;
    const screen = new Screen({
      widthCm: d.width_cm,
      heightCm: d.height_cm,
      widthPx: d.width_px,
      heightPx: d.height_px,
      cameraOffsetCm: d.camera_offset_cm,
    });
    close(screen.normToCm(c.norm), c.cm, 'cm');
    close(screen.normToPx(c.norm), c.px, 'px');
    close(screen.normToCamera(c.norm), c.camera, 'camera');
    close(screen.cmToNorm(c.cm), c.norm, 'cm -> norm');
    close(screen.pxToNorm(c.px), c.norm, 'px -> norm');
    close(screen.cameraToNorm(c.camera), c.norm, 'camera -> norm');
    const o = c.other_screen;
    const other = new Screen({ widthCm: o.width_cm, heightCm: o.height_cm, widthPx: o.width_px, heightPx: o.height_px, cameraOffsetCm: o.camera_offset_cm });
    const tr = screenTransform(screen, other);
    close(tr.apply(c.norm), c.other_norm, 'screen transform');
    close(tr.invert(c.other_norm), c.norm, 'screen transform inverse');
  }
});

test('face-scale estimate over a sequence matches Python', () => {
  const seq = golden.sequence;
  const geo = new FrameGeometry(intrinsicsOf(seq.intrinsics), faceModel);
  seq.frames.forEach((lm, k) => {
    const f = geo.process(lm);
    assert.equal(f.status, 'ok', f.message);
    close(f.recon.faceWidthCm, seq.face_width_cm[k], `frame ${k} face_width_cm`);
  });
});
