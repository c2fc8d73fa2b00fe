// Pure helpers of the landmark interface (no MediaPipe import, so they run in Node and workers).

import { NUM_LANDMARKS } from './landmark_ids.js';

/**
 * @typedef {import('./landmarks.js').ImageSource} ImageSource
 * @typedef {import('./landmarks.js').LandmarkResult} LandmarkResult
 */

/**
 * Pixel size of an image source.
 * @param {ImageSource} image
 * @returns {{width: number, height: number}}
 */
export function imageSize(image) {
  const anyImg = /** @type {any} */ (image);
  const width = anyImg.videoWidth || anyImg.naturalWidth || anyImg.width || 0;
  const height = anyImg.videoHeight || anyImg.naturalHeight || anyImg.height || 0;
  return { width, height };
}

/**
 * Pick the largest face (by landmark bounding-box area, as in Python) and convert it to pixels.
 * @param {Array<Array<{x: number, y: number, z: number}>>} faces  normalised landmarks per face
 * @param {number} width
 * @param {number} height
 * @returns {LandmarkResult}
 */
export function largestFaceToPixels(faces, width, height) {
  if (!faces || faces.length === 0) {
    return { facePresent: false, landmarksPx: null, numFaces: 0, width, height };
  }
  let best = null;
  let bestArea = -1;
  for (const face of faces) {
    let minU = Infinity, maxU = -Infinity, minV = Infinity, maxV = -Infinity;
    for (const p of face) {
      const u = p.x * width, v = p.y * height;
      if (u < minU) minU = u;
      if (u > maxU) maxU = u;
      if (v < minV) minV = v;
      if (v > maxV) maxV = v;
    }
    const area = (maxU - minU) * (maxV - minV);
    if (area > bestArea) {
      best = face;
      bestArea = area;
    }
  }
  if (best.length !== NUM_LANDMARKS) {
    throw new Error(`MediaPipe returned ${best.length} landmarks, expected ${NUM_LANDMARKS} (refineLandmarks off?)`);
  }
  const out = new Float64Array(NUM_LANDMARKS * 3);
  for (let i = 0; i < NUM_LANDMARKS; i++) {
    const p = best[i];
    out[3 * i] = p.x * width;
    out[3 * i + 1] = p.y * height;
    out[3 * i + 2] = p.z * width;
  }
  return { facePresent: true, landmarksPx: out, numFaces: faces.length, width, height };
}

