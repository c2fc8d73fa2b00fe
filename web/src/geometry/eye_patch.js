// The normalised eye patch: a homography that maps the eye region to an upright, centred
// 128 x 512 (height x width) RGB strip (paper, Implementation, "Data Preprocessing").
// Twin of webeyetrack/geometry/eye_patch.py (see its docstring for the construction).
//
// The warp follows cv2.warpPerspective(INTER_LINEAR, BORDER_CONSTANT, 0) bit for bit: for each
// destination pixel (x, y) (integer coordinates = pixel centres) the source point is H^-1 (x, y, 1);
// the value is the bilinear mix of the four neighbouring source pixels (OpenCV's fixed-point
// weights), taps outside the image count as 0.

import { EYE_PATCH_HEIGHT, EYE_PATCH_WIDTH, EYE_PATCH_WIDTH_PER_EYE_DISTANCE } from '../constants.js';
import { inv3 } from './arrays.js';

export const PATCH_H = EYE_PATCH_HEIGHT;
export const PATCH_W = EYE_PATCH_WIDTH;

/**
 * @typedef {import('./arrays.js').Mat3} Mat3
 * @typedef {import('./arrays.js').Vec3} Vec3
 * @typedef {import('./head_pose.js').FaceReconstruction} FaceReconstruction
 * @typedef {import('./camera.js').Intrinsics} Intrinsics
 *
 * @typedef {Object} RGBImage  an image as raw bytes, row-major
 * @property {Uint8Array | Uint8ClampedArray} data  width * height * channels bytes
 * @property {number} width
 * @property {number} height
 * @property {number} [channels]  3 (RGB) or 4 (RGBA, e.g. canvas ImageData); inferred from data.length
 */

/**
 * The eye rectangle's corners (top-left, top-right, bottom-right, bottom-left), camera frame, cm.
 * @param {FaceReconstruction} recon
 * @returns {Vec3[]}
 */
export function eyePatchCornersCm(recon) {
  const { right, left } = recon.eyeCentersCm;
  const eyeDist = Math.hypot(left[0] - right[0], left[1] - right[1], left[2] - right[2]);
  const halfW = (EYE_PATCH_WIDTH_PER_EYE_DISTANCE * eyeDist) / 2.0;
  const halfH = (halfW * PATCH_H) / PATCH_W;
  const R = recon.R;
  const ax = [R[0][0], R[1][0], R[2][0]];
  const ay = [R[0][1], R[1][1], R[2][1]];
  const o = recon.faceOriginCm;
  const corner = (sx, sy) => /** @type {Vec3} */ ([0, 1, 2].map((k) => o[k] + sx * halfW * ax[k] + sy * halfH * ay[k]));
  return [corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, 1)];
}

/**
 * 3x3 homography from image pixels to eye-patch pixels.
 * @param {FaceReconstruction} recon
 * @param {Intrinsics} intr
 * @returns {Mat3}
 */
export function eyePatchHomography(recon, intr) {
  const src = intr.project(eyePatchCornersCm(recon).flat());
  const dst = [-0.5, -0.5, PATCH_W - 0.5, -0.5, PATCH_W - 0.5, PATCH_H - 0.5, -0.5, PATCH_H - 0.5];
  return homographyFromPoints(src, dst);
}

/**
 * Solve A x = b (n x n) by Gaussian elimination with partial pivoting (as LAPACK's gesv).
 * @param {number[][]} A @param {number[]} b
 * @returns {number[]}
 */
export function solveLinear(A, b) {
  const n = b.length;
  const M = A.map((row, i) => [...row, b[i]]);
  for (let c = 0; c < n; c++) {
    let piv = c;
    for (let r = c + 1; r < n; r++) if (Math.abs(M[r][c]) > Math.abs(M[piv][c])) piv = r;
    if (Math.abs(M[piv][c]) < 1e-300) throw new RangeError('singular linear system');
    if (piv !== c) [M[c], M[piv]] = [M[piv], M[c]];
    for (let r = c + 1; r < n; r++) {
      const f = M[r][c] / M[c][c];
      if (f === 0) continue;
      for (let k = c; k <= n; k++) M[r][k] -= f * M[c][k];
    }
  }
  const x = new Array(n).fill(0);
  for (let r = n - 1; r >= 0; r--) {
    let s = M[r][n];
    for (let k = r + 1; k < n; k++) s -= M[r][k] * x[k];
    x[r] = s / M[r][r];
  }
  return x;
}

/**
 * Exact homography through four point pairs (direct linear solve, h33 = 1).
 * @param {ArrayLike<number>} src  4 x 2 flat (x, y)
 * @param {ArrayLike<number>} dst  4 x 2 flat (u, v)
 * @returns {Mat3}
 */
export function homographyFromPoints(src, dst) {
  const A = [];
  const b = [];
  for (let i = 0; i < 4; i++) {
    const x = src[2 * i], y = src[2 * i + 1], u = dst[2 * i], v = dst[2 * i + 1];
    A.push([x, y, 1, 0, 0, 0, -u * x, -u * y]);
    A.push([0, 0, 0, x, y, 1, -v * x, -v * y]);
    b.push(u, v);
  }
  const h = solveLinear(A, b);
  return [
    [h[0], h[1], h[2]],
    [h[3], h[4], h[5]],
    [h[6], h[7], 1.0],
  ];
}

/** Sub-pixel resolution of OpenCV's remap tables (INTER_BITS = 5, i.e. 1/32 px). */
const INTER_TAB = 32;
/** |coordinate| * 32 beyond this is far outside any image (keeps the integer maths in int32). */
const COORD_LIMIT = 2 ** 30;

/**
 * Bilinear warp of the image into the 128 x 512 x 3 RGB patch; outside the image is black.
 *
 * Bit-exact with cv2.warpPerspective(INTER_LINEAR, BORDER_CONSTANT, 0) on uint8 images: the
 * source coordinate H^-1 (x, y, 1) is rounded to 1/32 px, the four tap weights are integers
 * (32 - fx)(32 - fy) ... summing to 1024, and the result is (sum + 512) >> 10; taps outside the
 * image contribute the border value 0.
 *
 * @param {RGBImage} image  RGB or RGBA bytes (ImageData works as is)
 * @param {Mat3} H  image -> patch homography
 * @param {Uint8Array} [out]  reused output buffer of 128*512*3 bytes
 * @returns {Uint8Array}  128 x 512 x 3, row-major RGB
 */
export function warpEyePatch(image, H, out = new Uint8Array(PATCH_H * PATCH_W * 3)) {
  const { width: w, height: h, data } = image;
  const ch = image.channels ?? data.length / (w * h);
  if (ch !== 3 && ch !== 4) throw new RangeError(`image must be RGB or RGBA, got ${ch} channels`);
  if (data.length !== w * h * ch) throw new RangeError('image data length does not match width x height');
  if (out.length !== PATCH_H * PATCH_W * 3) throw new RangeError('output buffer must hold 128 x 512 x 3 bytes');
  const M = inv3(H);
  const [m00, m01, m02] = M[0], [m10, m11, m12] = M[1], [m20, m21, m22] = M[2];
  const stride = w * ch;
  if (patchInsideImage(M, w, h)) {
    if (ch === 4 && LITTLE_ENDIAN && data.byteOffset % 4 === 0) {
      return warpInteriorRGBA(new Uint32Array(data.buffer, data.byteOffset, w * h), w, M, out);
    }
    return warpInterior(data, stride, ch, M, out);
  }
  let o = 0;
  for (let y = 0; y < PATCH_H; y++) {
    for (let x = 0; x < PATCH_W; x++, o += 3) {
      let W = m20 * x + m21 * y + m22;
      W = W ? INTER_TAB / W : 0;
      const X = Math.round((m00 * x + m01 * y + m02) * W);
      const Y = Math.round((m10 * x + m11 * y + m12) * W);
      if (!(Math.abs(X) < COORD_LIMIT && Math.abs(Y) < COORD_LIMIT)) {
        out[o] = out[o + 1] = out[o + 2] = 0; // also NaN
        continue;
      }
      const x0 = X >> 5, y0 = Y >> 5; // floor
      if (x0 < -1 || x0 >= w || y0 < -1 || y0 >= h) {
        out[o] = out[o + 1] = out[o + 2] = 0;
        continue;
      }
      const ax = X & 31, ay = Y & 31;
      const w00 = (32 - ax) * (32 - ay), w01 = ax * (32 - ay), w10 = (32 - ax) * ay, w11 = ax * ay;
      const in0 = y0 >= 0, in1 = y0 + 1 < h, inL = x0 >= 0, inR = x0 + 1 < w;
      const base = y0 * stride + x0 * ch;
      if (in0 && in1 && inL && inR) {
        const b1 = base + stride;
        for (let c = 0; c < 3; c++) {
          out[o + c] =
            (w00 * data[base + c] + w01 * data[base + ch + c] + w10 * data[b1 + c] + w11 * data[b1 + ch + c] + 512) >> 10;
        }
        continue;
      }
      for (let c = 0; c < 3; c++) {
        let v = 0;
        if (in0 && inL) v += w00 * data[base + c];
        if (in0 && inR) v += w01 * data[base + ch + c];
        if (in1 && inL) v += w10 * data[base + stride + c];
        if (in1 && inR) v += w11 * data[base + stride + ch + c];
        out[o + c] = (v + 512) >> 10;
      }
    }
  }
  return out;
}

/**
 * Whether every tap of the warp lies inside the image: the patch's four corners map (through
 * M = H^-1) to points at least 1 px inside the image, with the projective denominator of one sign.
 * Then the whole patch maps into the convex hull of those four points (a projective map with no
 * zero of its denominator over the rectangle keeps it convex), so no pixel needs a border check.
 * @param {Mat3} M  patch -> image
 * @param {number} w
 * @param {number} h
 */
function patchInsideImage(M, w, h) {
  let sign = 0;
  for (const [x, y] of [[0, 0], [PATCH_W - 1, 0], [0, PATCH_H - 1], [PATCH_W - 1, PATCH_H - 1]]) {
    const W = M[2][0] * x + M[2][1] * y + M[2][2];
    const s = Math.sign(W);
    if (!s || (sign && s !== sign)) return false;
    sign = s;
    const X = (M[0][0] * x + M[0][1] * y + M[0][2]) / W;
    const Y = (M[1][0] * x + M[1][1] * y + M[1][2]) / W;
    if (!(X >= 1 && X <= w - 2 && Y >= 1 && Y <= h - 2)) return false;
  }
  return true;
}

/**
 * The warp when every tap is inside the image (patchInsideImage): the same arithmetic as the
 * general loop of warpEyePatch, without its border checks, so the bytes are the same. The source
 * coordinate times 32 is >= 32 here, where floor(v + 0.5) is Math.round(v) exactly (v + 0.5 is
 * representable), and the int32 truncation `| 0` is that floor.
 * @param {Uint8Array | Uint8ClampedArray} data
 * @param {number} stride  bytes per image row
 * @param {number} ch  3 or 4
 * @param {Mat3} M  patch -> image
 * @param {Uint8Array} out
 */
function warpInterior(data, stride, ch, M, out) {
  const [m00, m01, m02] = M[0], [m10, m11, m12] = M[1], [m20, m21, m22] = M[2];
  let o = 0;
  for (let y = 0; y < PATCH_H; y++) {
    const r0 = m01 * y, r1 = m11 * y, r2 = m21 * y;
    for (let x = 0; x < PATCH_W; x++, o += 3) {
      const W = INTER_TAB / (m20 * x + r2 + m22);
      const X = ((m00 * x + r0 + m02) * W + 0.5) | 0;
      const Y = ((m10 * x + r1 + m12) * W + 0.5) | 0;
      const ax = X & 31, ay = Y & 31;
      const w00 = (32 - ax) * (32 - ay), w01 = ax * (32 - ay), w10 = (32 - ax) * ay, w11 = ax * ay;
      const b0 = (Y >> 5) * stride + (X >> 5) * ch, b1 = b0 + stride;
      out[o] = (w00 * data[b0] + w01 * data[b0 + ch] + w10 * data[b1] + w11 * data[b1 + ch] + 512) >> 10;
      out[o + 1] = (w00 * data[b0 + 1] + w01 * data[b0 + ch + 1] + w10 * data[b1 + 1] + w11 * data[b1 + ch + 1] + 512) >> 10;
      out[o + 2] = (w00 * data[b0 + 2] + w01 * data[b0 + ch + 2] + w10 * data[b1 + 2] + w11 * data[b1 + ch + 2] + 512) >> 10;
    }
  }
  return out;
}

/** Whether a Uint32 read of RGBA bytes has R in its low byte (every browser's platform). */
const LITTLE_ENDIAN = new Uint8Array(new Uint32Array([1]).buffer)[0] === 1;

/**
 * warpInterior for RGBA images, reading each tap as one 32-bit word (R in the low byte) instead
 * of three bytes: 4 typed-array reads per pixel instead of 12, the same arithmetic and the same
 * bytes. It is the live tracker's case (canvas ImageData); 1.1-1.2x faster in Node. The tap
 * arithmetic (X, Y, the four weights) is warpInterior's written out again on purpose: a helper
 * would hand six numbers back through an object for every one of the 65,536 pixels.
 * @param {Uint32Array} px  the image's pixels, one word each
 * @param {number} w  image width (words per row)
 * @param {Mat3} M  patch -> image
 * @param {Uint8Array} out
 */
function warpInteriorRGBA(px, w, M, out) {
  const [m00, m01, m02] = M[0], [m10, m11, m12] = M[1], [m20, m21, m22] = M[2];
  let o = 0;
  for (let y = 0; y < PATCH_H; y++) {
    const r0 = m01 * y, r1 = m11 * y, r2 = m21 * y;
    for (let x = 0; x < PATCH_W; x++, o += 3) {
      const W = INTER_TAB / (m20 * x + r2 + m22);
      const X = ((m00 * x + r0 + m02) * W + 0.5) | 0;
      const Y = ((m10 * x + r1 + m12) * W + 0.5) | 0;
      const ax = X & 31, ay = Y & 31;
      const w00 = (32 - ax) * (32 - ay), w01 = ax * (32 - ay), w10 = (32 - ax) * ay, w11 = ax * ay;
      const i0 = (Y >> 5) * w + (X >> 5), i1 = i0 + w;
      const p00 = px[i0], p01 = px[i0 + 1], p10 = px[i1], p11 = px[i1 + 1];
      out[o] = (w00 * (p00 & 255) + w01 * (p01 & 255) + w10 * (p10 & 255) + w11 * (p11 & 255) + 512) >> 10;
      out[o + 1] =
        (w00 * ((p00 >>> 8) & 255) + w01 * ((p01 >>> 8) & 255) + w10 * ((p10 >>> 8) & 255) + w11 * ((p11 >>> 8) & 255) + 512) >> 10;
      out[o + 2] =
        (w00 * ((p00 >>> 16) & 255) + w01 * ((p01 >>> 16) & 255) + w10 * ((p10 >>> 16) & 255) + w11 * ((p11 >>> 16) & 255) + 512) >> 10;
    }
  }
  return out;
}

/**
 * RGBA bytes of a 128 x 512 RGB patch, ready for `new ImageData(rgba, 512, 128)`.
 * @param {Uint8Array} patch  128*512*3 RGB
 * @returns {Uint8ClampedArray}
 */
export function patchToRGBA(patch) {
  const n = patch.length / 3;
  const rgba = new Uint8ClampedArray(4 * n);
  for (let i = 0; i < n; i++) {
    rgba[4 * i] = patch[3 * i];
    rgba[4 * i + 1] = patch[3 * i + 1];
    rgba[4 * i + 2] = patch[3 * i + 2];
    rgba[4 * i + 3] = 255;
  }
  return rgba;
}
