// The model inputs of the CPU landmark path: a rotated region of the frame resampled to the
// model's grid, as MediaPipe's ImageToTensorCalculator does it on the CPU (OpenCV
// warpPerspective, INTER_LINEAR on the 8-bit image, then convertTo float with a scale and offset).
// Bilinear weights follow OpenCV's fixed-point rule (1/32 px, integer weights summing to 1024),
// the same rule as the eye patch (geometry/eye_patch.js), so the 8-bit crop matches OpenCV's.

/**
 * @typedef {import('../geometry/eye_patch.js').RGBImage} RGBImage
 * @typedef {'zero' | 'replicate'} BorderMode
 */

const COORD_LIMIT = 2 ** 30;

/**
 * Resample an image region into a float tensor buffer (H x W x 3, row-major RGB).
 * @param {RGBImage} image  RGB or RGBA bytes
 * @param {number[]} affine  [a, b, c, d, e, f]: output pixel (x, y) samples image (a x + b y + c, d x + e y + f)
 * @param {number} outW @param {number} outH
 * @param {{border: BorderMode, scale: number, offset: number, out?: Float32Array}} opts
 *   value = byte * scale + offset (e.g. 1/255, 0 for [0, 1]; 2/255, -1 for [-1, 1]);
 *   'zero' borders read as byte 0, 'replicate' clamps to the nearest edge pixel
 * @returns {Float32Array}
 */
export function cropToTensor(image, affine, outW, outH, opts) {
  const { width: w, height: h, data } = image;
  const ch = image.channels ?? data.length / (w * h);
  if (ch !== 3 && ch !== 4) throw new RangeError(`image must be RGB or RGBA, got ${ch} channels`);
  if (data.length !== w * h * ch) throw new RangeError('image data length does not match width x height');
  const out = opts.out ?? new Float32Array(outW * outH * 3);
  if (out.length !== outW * outH * 3) throw new RangeError(`output buffer must hold ${outW} x ${outH} x 3 floats`);
  const { scale, offset } = opts;
  const replicate = opts.border === 'replicate';
  const [a, b, c, d, e, f] = affine;
  const stride = w * ch;
  const px = [0, 0, 0];
  let o = 0;
  for (let y = 0; y < outH; y++) {
    for (let x = 0; x < outW; x++, o += 3) {
      const X = Math.round((a * x + b * y + c) * 32);
      const Y = Math.round((d * x + e * y + f) * 32);
      if (!(Math.abs(X) < COORD_LIMIT && Math.abs(Y) < COORD_LIMIT)) {
        out[o] = out[o + 1] = out[o + 2] = offset;
        continue;
      }
      const x0 = X >> 5, y0 = Y >> 5;
      const ax = X & 31, ay = Y & 31;
      const w00 = (32 - ax) * (32 - ay), w01 = ax * (32 - ay), w10 = (32 - ax) * ay, w11 = ax * ay;
      if (x0 >= 0 && y0 >= 0 && x0 + 1 < w && y0 + 1 < h) {
        const p = y0 * stride + x0 * ch, q = p + stride;
        for (let k = 0; k < 3; k++) {
          const v = (w00 * data[p + k] + w01 * data[p + ch + k] + w10 * data[q + k] + w11 * data[q + ch + k] + 512) >> 10;
          out[o + k] = v * scale + offset;
        }
        continue;
      }
      if (replicate) {
        const xa = Math.min(Math.max(x0, 0), w - 1), xb = Math.min(Math.max(x0 + 1, 0), w - 1);
        const ya = Math.min(Math.max(y0, 0), h - 1), yb = Math.min(Math.max(y0 + 1, 0), h - 1);
        const p0 = ya * stride, p1 = yb * stride;
        for (let k = 0; k < 3; k++) {
          px[k] = (w00 * data[p0 + xa * ch + k] + w01 * data[p0 + xb * ch + k] + w10 * data[p1 + xa * ch + k] +
            w11 * data[p1 + xb * ch + k] + 512) >> 10;
        }
      } else {
        const in0 = y0 >= 0 && y0 < h, in1 = y0 + 1 >= 0 && y0 + 1 < h;
        const inL = x0 >= 0 && x0 < w, inR = x0 + 1 >= 0 && x0 + 1 < w;
        const base = y0 * stride + x0 * ch;
        for (let k = 0; k < 3; k++) {
          let v = 0;
          if (in0 && inL) v += w00 * data[base + k];
          if (in0 && inR) v += w01 * data[base + ch + k];
          if (in1 && inL) v += w10 * data[base + stride + k];
          if (in1 && inR) v += w11 * data[base + stride + ch + k];
          px[k] = (v + 512) >> 10;
        }
      }
      out[o] = px[0] * scale + offset;
      out[o + 1] = px[1] * scale + offset;
      out[o + 2] = px[2] * scale + offset;
    }
  }
  return out;
}
