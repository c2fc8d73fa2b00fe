// Image statistics of a frame (no DOM): the face's bounding box and its mean brightness. Used by the
// tracker's frame features (faceLuma) and by the demo's positioning guide.

/**
 * Bounding box of the landmarks, px.
 * @param {ArrayLike<number>} lm  478*3 (u, v, z) px
 * @returns {{u0: number, v0: number, u1: number, v1: number}}
 */
export function landmarkBox(lm) {
  let u0 = Infinity, v0 = Infinity, u1 = -Infinity, v1 = -Infinity;
  for (let i = 0; i < lm.length; i += 3) {
    u0 = Math.min(u0, lm[i]);
    u1 = Math.max(u1, lm[i]);
    v0 = Math.min(v0, lm[i + 1]);
    v1 = Math.max(v1, lm[i + 1]);
  }
  return { u0, v0, u1, v1 };
}

/**
 * Mean luminance (Rec. 601 luma, 0-255) of an RGB or RGBA image inside a box, on every `stride`-th pixel.
 * @param {{data: ArrayLike<number>, width: number, height: number, channels?: number}} image  RGBA unless channels says 3
 * @param {{u0: number, v0: number, u1: number, v1: number}} box  px
 * @param {number} [stride=3]
 * @returns {number | null}  null when the box holds no pixel
 */
export function meanLuma(image, box, stride = 3) {
  const c = image.channels ?? 4;
  const x0 = Math.max(0, Math.floor(box.u0)), x1 = Math.min(image.width - 1, Math.ceil(box.u1));
  const y0 = Math.max(0, Math.floor(box.v0)), y1 = Math.min(image.height - 1, Math.ceil(box.v1));
  let sum = 0, n = 0;
  for (let y = y0; y <= y1; y += stride) {
    for (let x = x0; x <= x1; x += stride) {
      const k = c * (y * image.width + x);
      sum += 0.299 * image.data[k] + 0.587 * image.data[k + 1] + 0.114 * image.data[k + 2];
      n++;
    }
  }
  return n ? sum / n : null;
}
