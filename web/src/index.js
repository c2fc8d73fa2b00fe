// WebEyeTrack browser library: face landmarks and the shared face-geometry core.
//
//   import { createFaceLandmarker, FaceModel, Intrinsics, FrameGeometry } from '/static/webeyetrack.js';
//   const landmarker = await createFaceLandmarker();              // assets from /vendor/face_mesh/
//   const faceModel = await FaceModel.load();                      // /assets/face_geometry.json
//   const geometry = new FrameGeometry(Intrinsics.fromFov(640, 480), faceModel);
//   const lm = await landmarker.detect(video);
//   const features = geometry.process(lm.landmarksPx, imageData, lm.numFaces);
//
// Conventions (same as the Python package, see webeyetrack/__init__.py): camera frame x right,
// y down, z forward, cm; landmarks 478 x (u, v, z*width) px; "right eye" = the subject's right.

export * from './geometry/index.js';
export * as constants from './constants.js';
export * as landmarkIds from './landmark_ids.js';
export {
  createFaceLandmarker,
  largestFaceToPixels,
  imageSize,
  DEFAULT_FACE_MESH_BASE,
  DEFAULT_TASKS_WASM_BASE,
} from './landmarks.js';
// The CPU landmark path (MediaPipe's face mesh on TF.js; pass your TF.js module as options.tf).
export { chooseMeshThreads, createCpuFaceLandmarker, CpuFaceLandmarker, DEFAULT_LANDMARK_MODEL_BASE } from './landmarks/cpu_landmarker.js';

// The tracker: WebEyeTrack plus its pipeline pieces, usable on their own.
export { WebEyeTrack } from './tracker/web_eye_track.js';
export { Tracker } from './tracker/tracker.js';
export { createRpc, serveRpc, withTransfer } from './rpc.js';
export { FrameLoop } from './tracker/frame_loop.js';
export { createLandmarkStage, LANDMARK_CHOICES } from './tracker/landmark_stage.js';
export { TRACKER_DEFAULTS } from './tracker/options.js';
export { OneEuroFilter, ONE_EURO_DEFAULTS, smoothingAlpha } from './tracker/one_euro.js';
export { FixationDetector, FIXATION_DEFAULTS, angularVelocityDegS } from './tracker/fixation.js';
export { makeGazeSample, gazeConfidence, headPoseFrom, GAZE_STATES } from './tracker/sample.js';
export { validationMetrics, targetGrid } from './tracker/metrics.js';
export { CalibrationCollector, CALIBRATION_DEFAULTS } from './tracker/calibration.js';
export { GazePipeline } from './tracker/pipeline.js';
export { GazeModel, poseVector, checkCard } from './tracker/gaze_model.js';
export { ASSET_LAYOUT, assetUrls, openModuleWorker } from './assets.js';

export const VERSION = '0.1.0';
