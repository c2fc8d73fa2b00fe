// The geometry core (plain ES modules, no framework, usable in a Web Worker).
export { Intrinsics } from './camera.js';
export { FaceModel, DEFAULT_FACE_GEOMETRY_URL } from './face_model.js';
export { eyeAspectRatio, eyeState } from './eye_state.js';
export {
  MeasurementError,
  FaceScaleEstimator,
  weightedProcrustes,
  unitDepthCloud,
  irisDiameter,
  faceWidthFromIris,
  refineDepth,
  eulerAnglesDeg,
  rotationFromEulerDeg,
  reconstructFace,
} from './head_pose.js';
export {
  PATCH_H,
  PATCH_W,
  eyePatchCornersCm,
  eyePatchHomography,
  homographyFromPoints,
  warpEyePatch,
  patchToRGBA,
} from './eye_patch.js';
export { Screen, angularErrorDeg } from './screen.js';
export { FrameGeometry, EYE_FEATURE_NAMES, irisOffsets } from './frame.js';
export { jacobiEigenSymmetric, quaternionToMatrix } from './linalg.js';
export { asLandmarks, asPoints } from './arrays.js';
