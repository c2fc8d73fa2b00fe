// Regions of interest of the CPU landmark path, as MediaPipe's face mesh graph computes them
// (DetectionsToRectsCalculator + RectTransformationCalculator in
// modules/face_landmark/face_detection_front_detection_to_roi.pbtxt and
// face_landmark_landmarks_to_roi.pbtxt): a box -> its centre and size, rotated so that two
// keypoints lie level, then made square on its long side and scaled by 1.5.
//
// A Roi is normalised to the image (xCenter, yCenter, width, height in [0, 1] of the image width
// or height) with `rotation` in radians, as MediaPipe's NormalizedRect; pixel forms are derived.

/** Scale of the region around the face box (both graphs): 1.5 in x and y. */
export const ROI_SCALE = 1.5;
/** Keypoints whose line sets the rotation: detector eyes (0, 1); mesh eye corners (33, 263). */
export const DETECTION_ROTATION_KEYPOINTS = Object.freeze([0, 1]);
export const LANDMARK_ROTATION_KEYPOINTS = Object.freeze([33, 263]);

/**
 * @typedef {Object} Roi  normalised rotated rectangle (MediaPipe NormalizedRect)
 * @property {number} xCenter
 * @property {number} yCenter
 * @property {number} width
 * @property {number} height
 * @property {number} rotation  radians, clockwise on screen (image y down)
 */

/** Angle wrapped to [-pi, pi). */
export function normalizeRadians(a) {
  return a - 2 * Math.PI * Math.floor((a + Math.PI) / (2 * Math.PI));
}

/**
 * Rotation that makes the line from keypoint `start` to keypoint `end` horizontal.
 * @param {number} x0 @param {number} y0 @param {number} x1 @param {number} y1  pixels
 */
export function rotationFromKeypoints(x0, y0, x1, y1) {
  return normalizeRadians(0 - Math.atan2(-(y1 - y0), x1 - x0));
}

/**
 * The region the next model looks at: a normalised box with a rotation, made square on its long
 * side (in pixels) and scaled by ROI_SCALE.
 * @param {{xmin: number, ymin: number, width: number, height: number}} box  normalised
 * @param {number} rotation  radians
 * @param {number} imageWidth @param {number} imageHeight
 * @returns {Roi}
 */
export function roiFromBox(box, rotation, imageWidth, imageHeight) {
  const longSide = Math.max(box.width * imageWidth, box.height * imageHeight);
  return {
    xCenter: box.xmin + box.width / 2,
    yCenter: box.ymin + box.height / 2,
    width: (longSide / imageWidth) * ROI_SCALE,
    height: (longSide / imageHeight) * ROI_SCALE,
    rotation,
  };
}

/**
 * The region for the next frame from this frame's landmarks (MediaPipe's tracking ROI).
 * @param {Float32Array | Float64Array} norm  N x 3 normalised landmarks (x, y in [0, 1] of the image)
 * @param {number} imageWidth @param {number} imageHeight
 * @returns {Roi}
 */
export function roiFromLandmarks(norm, imageWidth, imageHeight) {
  let xmin = Infinity, xmax = -Infinity, ymin = Infinity, ymax = -Infinity;
  for (let i = 0; i < norm.length; i += 3) {
    const x = norm[i], y = norm[i + 1];
    if (x < xmin) xmin = x;
    if (x > xmax) xmax = x;
    if (y < ymin) ymin = y;
    if (y > ymax) ymax = y;
  }
  const [a, b] = LANDMARK_ROTATION_KEYPOINTS;
  const rotation = rotationFromKeypoints(
    norm[3 * a] * imageWidth, norm[3 * a + 1] * imageHeight, norm[3 * b] * imageWidth, norm[3 * b + 1] * imageHeight,
  );
  return roiFromBox({ xmin, ymin, width: xmax - xmin, height: ymax - ymin }, rotation, imageWidth, imageHeight);
}

/**
 * The affine map from a model input's pixel grid to image pixels for a rotated region, as
 * ImageToTensorCalculator builds it (cv::boxPoints -> getPerspectiveTransform): output pixel
 * (x, y) samples the image at `[a, b, c; d, e, f] * (x, y, 1)`; output (0, 0) is the region's
 * top-left corner, (outW, outH) its bottom-right.
 * @param {{cx: number, cy: number, width: number, height: number, rotation: number}} rect  pixels
 * @param {number} outW @param {number} outH
 * @returns {number[]}  [a, b, c, d, e, f]
 */
export function regionToImageAffine(rect, outW, outH) {
  const cos = Math.cos(rect.rotation), sin = Math.sin(rect.rotation);
  const sx = rect.width / outW, sy = rect.height / outH;
  // image = c + (x/outW - 1/2) w u + (y/outH - 1/2) h v, u = (cos, sin), v = (-sin, cos)
  return [
    cos * sx, -sin * sy, rect.cx - (rect.width / 2) * cos + (rect.height / 2) * sin,
    sin * sx, cos * sy, rect.cy - (rect.width / 2) * sin - (rect.height / 2) * cos,
  ];
}

/** A normalised Roi in pixels. */
export function roiToPixels(roi, imageWidth, imageHeight) {
  return {
    cx: roi.xCenter * imageWidth,
    cy: roi.yCenter * imageHeight,
    width: roi.width * imageWidth,
    height: roi.height * imageHeight,
    rotation: roi.rotation,
  };
}
