// SSD anchor centres of MediaPipe's short-range face detector (SsdAnchorsCalculator with
// fixed_anchor_size: every anchor is 1 x 1, only its centre matters). Options as in MediaPipe's
// modules/face_detection/face_detection_short_range.pbtxt.

/**
 * @typedef {Object} AnchorOptions
 * @property {number} inputWidth   model input width (px)
 * @property {number} inputHeight  model input height (px)
 * @property {number[]} strides    one per layer; consecutive equal strides share one grid
 * @property {number} anchorsPerLayer  aspect ratios + the interpolated one (2 for the face detector)
 * @property {number} [offset=0.5] anchor centre offset within its cell
 */

/** The face detector's anchors: 128 x 128 input, strides 8, 16, 16, 16, 2 anchors per layer. */
export const SHORT_RANGE_ANCHORS = Object.freeze({
  inputWidth: 128,
  inputHeight: 128,
  strides: [8, 16, 16, 16],
  anchorsPerLayer: 2,
  offset: 0.5,
});

/**
 * Anchor centres, normalised to the model input ([0, 1]), in the model's output order.
 * @param {AnchorOptions} opts
 * @returns {Float32Array}  2 * N values (x, y) per anchor
 */
export function ssdAnchorCentres(opts) {
  const { inputWidth, inputHeight, strides, anchorsPerLayer } = opts;
  const offset = opts.offset ?? 0.5;
  const out = [];
  let layer = 0;
  while (layer < strides.length) {
    let last = layer;
    while (last < strides.length && strides[last] === strides[layer]) last++;
    const perCell = anchorsPerLayer * (last - layer);
    const fh = Math.ceil(inputHeight / strides[layer]);
    const fw = Math.ceil(inputWidth / strides[layer]);
    for (let y = 0; y < fh; y++) {
      for (let x = 0; x < fw; x++) {
        for (let a = 0; a < perCell; a++) out.push((x + offset) / fw, (y + offset) / fh);
      }
    }
    layer = last;
  }
  return Float32Array.from(out);
}
