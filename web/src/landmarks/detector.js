// Face detection of the CPU landmark path: MediaPipe's short-range face detector
// (face_detection_short_range.tflite, as the TF.js graph model facemesh-detection-short) and the
// post-processing of MediaPipe's modules/face_detection/face_detection.pbtxt: the whole frame
// letterboxed into 128 x 128 in [-1, 1], 896 SSD anchors decoded (a score logit, then 16 box and
// keypoint values per anchor: the TF.js conversion concatenates MediaPipe's two outputs), sigmoid score >= 0.5, weighted non-maximum suppression (IoU 0.3), and the
// boxes and 6 keypoints mapped back to the frame (normalised to its width and height).

import { SHORT_RANGE_ANCHORS, ssdAnchorCentres } from './anchors.js';
import { regionToImageAffine } from './roi.js';
import { cropToTensor } from './warp.js';

export const DETECTOR_INPUT = 128;
/** Values per anchor in the model output: score logit (1), box (4), 6 keypoints (12). */
export const DETECTOR_VALUES = 17;
export const DETECTOR_NUM_KEYPOINTS = 6;
/** TensorsToDetectionsCalculator options of the short-range graph. */
export const DETECTOR_SCORE_THRESHOLD = 0.5;
export const DETECTOR_SCORE_CLIP = 100;
export const DETECTOR_COORD_SCALE = 128;
/** NonMaxSuppressionCalculator: IoU above which boxes merge (WEIGHTED). */
export const DETECTOR_NMS_IOU = 0.3;

const ANCHORS = ssdAnchorCentres(SHORT_RANGE_ANCHORS);

/**
 * @typedef {import('../geometry/eye_patch.js').RGBImage} RGBImage
 * @typedef {Object} Detection  normalised to the frame (or, before projection, to the model input)
 * @property {number} score  sigmoid of the model's logit
 * @property {{xmin: number, ymin: number, width: number, height: number}} box
 * @property {Float32Array} keypoints  6 x (x, y): eyes (subject's right, left), nose, mouth, ears
 */

/**
 * The letterboxed detector input of a frame and the map back from model-input coordinates.
 * @param {RGBImage} image
 * @param {Float32Array} [out]  reused 128*128*3 buffer
 * @returns {{input: Float32Array, toImage: (x: number, y: number) => [number, number]}}
 *   toImage maps a point normalised to the model input to one normalised to the frame
 */
export function detectorInput(image, out) {
  const { width: w, height: h } = image;
  // ImageToTensorCalculator keep_aspect_ratio: the whole frame, padded to a square on its short side.
  const side = Math.max(w, h);
  const rect = { cx: w / 2, cy: h / 2, width: side, height: side, rotation: 0 };
  const affine = regionToImageAffine(rect, DETECTOR_INPUT, DETECTOR_INPUT);
  const input = cropToTensor(image, affine, DETECTOR_INPUT, DETECTOR_INPUT, {
    border: 'zero', scale: 2 / 255, offset: -1, out,
  });
  const toImage = (x, y) => [(rect.cx + (x - 0.5) * side) / w, (rect.cy + (y - 0.5) * side) / h];
  return { input, toImage };
}

/**
 * Decode the raw model output into scored detections (model-input coordinates), anchor order.
 * @param {Float32Array} raw  896 x 17 values
 * @param {number} [scoreThreshold]
 * @returns {Detection[]}
 */
export function decodeDetections(raw, scoreThreshold = DETECTOR_SCORE_THRESHOLD) {
  const n = ANCHORS.length / 2;
  if (raw.length !== n * DETECTOR_VALUES) throw new RangeError(`detector output must hold ${n} x ${DETECTOR_VALUES} values, got ${raw.length}`);
  const s = DETECTOR_COORD_SCALE;
  /** @type {Detection[]} */
  const out = [];
  for (let i = 0; i < n; i++) {
    const o = i * DETECTOR_VALUES;
    let logit = raw[o];
    logit = Math.min(Math.max(logit, -DETECTOR_SCORE_CLIP), DETECTOR_SCORE_CLIP);
    const score = 1 / (1 + Math.exp(-logit));
    if (score < scoreThreshold) continue;
    const ax = ANCHORS[2 * i], ay = ANCHORS[2 * i + 1];
    // reverse_output_order: x, y, w, h; fixed anchors are 1 x 1
    const xc = raw[o + 1] / s + ax, yc = raw[o + 2] / s + ay;
    const bw = raw[o + 3] / s, bh = raw[o + 4] / s;
    const keypoints = new Float32Array(2 * DETECTOR_NUM_KEYPOINTS);
    for (let k = 0; k < DETECTOR_NUM_KEYPOINTS; k++) {
      keypoints[2 * k] = raw[o + 5 + 2 * k] / s + ax;
      keypoints[2 * k + 1] = raw[o + 6 + 2 * k] / s + ay;
    }
    out.push({ score, box: { xmin: xc - bw / 2, ymin: yc - bh / 2, width: bw, height: bh }, keypoints });
  }
  return out;
}

function iou(a, b) {
  const x0 = Math.max(a.xmin, b.xmin), y0 = Math.max(a.ymin, b.ymin);
  const x1 = Math.min(a.xmin + a.width, b.xmin + b.width), y1 = Math.min(a.ymin + a.height, b.ymin + b.height);
  if (x1 <= x0 || y1 <= y0) return 0;
  const inter = (x1 - x0) * (y1 - y0);
  const union = a.width * a.height + b.width * b.height - inter;
  return union > 0 ? inter / union : 0;
}

/**
 * MediaPipe's WEIGHTED non-maximum suppression: the best remaining detection absorbs every one
 * overlapping it by more than `iouThreshold` (itself included); its box and keypoints become the
 * score-weighted means of that group, its score stays its own.
 * @param {Detection[]} dets
 * @param {number} [iouThreshold]
 * @returns {Detection[]}  best first
 */
export function weightedNms(dets, iouThreshold = DETECTOR_NMS_IOU) {
  let remaining = [...dets].sort((p, q) => q.score - p.score);
  const out = [];
  while (remaining.length) {
    const top = remaining[0];
    const group = [top], rest = [];
    for (let i = 1; i < remaining.length; i++) {
      const d = remaining[i];
      (iou(d.box, top.box) > iouThreshold ? group : rest).push(d);
    }
    let total = 0, x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    const kp = new Float32Array(top.keypoints.length);
    for (const d of group) {
      total += d.score;
      x0 += d.box.xmin * d.score;
      y0 += d.box.ymin * d.score;
      x1 += (d.box.xmin + d.box.width) * d.score;
      y1 += (d.box.ymin + d.box.height) * d.score;
      for (let k = 0; k < kp.length; k++) kp[k] += d.keypoints[k] * d.score;
    }
    if (total > 0) {
      for (let k = 0; k < kp.length; k++) kp[k] /= total;
      out.push({ score: top.score, box: { xmin: x0 / total, ymin: y0 / total, width: (x1 - x0) / total, height: (y1 - y0) / total }, keypoints: kp });
    } else {
      out.push(top);
    }
    remaining = rest;
  }
  return out;
}

/**
 * Map a detection from model-input coordinates to the frame (DetectionProjectionCalculator).
 * @param {Detection} det
 * @param {(x: number, y: number) => [number, number]} toImage
 * @returns {Detection}
 */
export function projectDetection(det, toImage) {
  const [xa, ya] = toImage(det.box.xmin, det.box.ymin);
  const [xb, yb] = toImage(det.box.xmin + det.box.width, det.box.ymin + det.box.height);
  const keypoints = new Float32Array(det.keypoints.length);
  for (let k = 0; k < keypoints.length; k += 2) {
    const [x, y] = toImage(det.keypoints[k], det.keypoints[k + 1]);
    keypoints[k] = x;
    keypoints[k + 1] = y;
  }
  return {
    score: det.score,
    box: { xmin: Math.min(xa, xb), ymin: Math.min(ya, yb), width: Math.abs(xb - xa), height: Math.abs(yb - ya) },
    keypoints,
  };
}
