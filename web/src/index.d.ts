// Type declarations of the WebEyeTrack browser library (web/dist/webeyetrack.js).
// Conventions: camera frame x right, y down, z forward, cm; landmarks 478 x (u, v, z*width) px,
// flat row-major Float64Array(1434); 3x3 matrices as three row arrays; "right" = subject's right.

export declare const VERSION: string;

export type Mat3 = number[][];
export type Vec3 = [number, number, number];
export type Vec2 = [number, number];
export type LandmarksInput = Float64Array | Float32Array | number[] | number[][];
export type ImageSource = HTMLVideoElement | HTMLImageElement | HTMLCanvasElement | ImageBitmap | OffscreenCanvas;

export interface RGBImage {
  data: Uint8Array | Uint8ClampedArray;
  width: number;
  height: number;
  /** 3 (RGB) or 4 (RGBA, e.g. ImageData); inferred from data.length when absent */
  channels?: number;
}

// ---- landmarks ----
export interface LandmarkResult {
  facePresent: boolean;
  /** 478*3 values (u, v, z*width) px, null without a face */
  landmarksPx: Float64Array | null;
  numFaces: number;
  width: number;
  height: number;
}
export interface FaceLandmarkerOptions {
  /** URL prefix of @mediapipe/face_mesh's files (default '/vendor/face_mesh/') */
  assetBase?: string;
  /** faces looked for; the largest is returned, all are counted (default 4) */
  maxFaces?: number;
  minDetectionConfidence?: number;
  minTrackingConfidence?: number;
  /** a face_landmarker.task URL: switches to @mediapipe/tasks-vision */
  taskModelUrl?: string | null;
  /** URL prefix of tasks-vision's wasm (default '/vendor/tasks-vision/') */
  tasksWasmBase?: string;
  delegate?: 'CPU' | 'GPU';
}
export interface FaceLandmarker {
  readonly backend: 'face_mesh' | 'tasks-vision';
  detect(image: ImageSource): Promise<LandmarkResult>;
  close(): void;
}
export declare function createFaceLandmarker(options?: FaceLandmarkerOptions): Promise<FaceLandmarker>;
export declare function largestFaceToPixels(faces: Array<Array<{ x: number; y: number; z: number }>>, width: number, height: number): LandmarkResult;
export declare function imageSize(image: ImageSource): { width: number; height: number };
export declare const DEFAULT_FACE_MESH_BASE: string;

/** A landmark result of the CPU path: a LandmarkResult plus what the path did for this frame. */
export interface CpuLandmarkResult extends LandmarkResult {
  /** the face detector ran for this frame (no face was tracked, or static-image mode) */
  detected: boolean;
  /** the mesh's face-presence score in [0, 1] (0 without a face) */
  presence: number;
  /** the normalised rotated region the mesh looked at */
  roi: { xCenter: number; yCenter: number; width: number; height: number; rotation: number } | null;
  timings: { detectorMs: number; meshMs: number; totalMs: number };
}
export interface CpuLandmarkerOptions {
  /** the caller's TF.js module (its backend as set, e.g. 'wasm') */
  tf: unknown;
  /** URL prefix of the detector and mesh graph models ['/assets/landmarks/'] */
  modelBase?: string;
  /** tf.io handlers instead of URLs */
  ioHandlers?: { detector: unknown; mesh?: unknown };
  /** where the mesh runs: onnxruntime-web ('onnx'), TF.js ('tfjs'), or onnx with TF.js when it cannot start ['auto'] */
  meshRuntime?: 'auto' | 'onnx' | 'tfjs';
  /** onnxruntime-web threads of the mesh; more than 1 only on a cross-origin isolated page ['auto': 2 there with 2+ cores, else 1] */
  meshThreads?: 'auto' | number;
  /** the onnxruntime-web module (else imported from ortBase) */
  ort?: unknown;
  /** URL folder of onnxruntime-web's ort.wasm.min.mjs and wasm ['/vendor/onnxruntime-web/'] */
  ortBase?: string;
  /** the ONNX mesh, URL or bytes [modelBase + 'facemesh-attention.onnx'] */
  onnxModel?: string | Uint8Array;
  /** detect on every call instead of tracking [false] */
  staticImageMode?: boolean;
  minDetectionConfidence?: number;
  minTrackingConfidence?: number;
}
/** MediaPipe's face mesh pipeline on wasm (the tracker's 'cpu' landmark path). */
export declare class CpuFaceLandmarker {
  readonly backend: 'cpu';
  /** where the mesh runs, and why */
  readonly meshRuntime: 'onnx' | 'tfjs';
  readonly meshRuntimeReason: string;
  /** onnxruntime threads the mesh runs on (1 on TF.js), and why */
  readonly meshThreads: number;
  readonly meshThreadsReason: string;
  /** landmarks of the tracked (or newly detected) face; image: RGBA (ImageData) or RGB bytes; calls run in order */
  detect(image: { data: Uint8Array | Uint8ClampedArray; width: number; height: number; channels?: number }): Promise<CpuLandmarkResult>;
  /** forget the tracked face: the next frame runs the detector */
  reset(): void;
  close(): void;
}
export declare function createCpuFaceLandmarker(options: CpuLandmarkerOptions): Promise<CpuFaceLandmarker>;
/** onnxruntime-web threads for the mesh: 'auto' is 2 when cross-origin isolated with 2+ cores, else 1; more than 1 falls back to 1 without isolation */
export declare function chooseMeshThreads(o: { requested?: 'auto' | number; crossOriginIsolated?: boolean; hardwareConcurrency?: number }): { threads: number; reason: string };
export declare const DEFAULT_LANDMARK_MODEL_BASE: string;
export declare const DEFAULT_TASKS_WASM_BASE: string;

// ---- camera ----
export declare class Intrinsics {
  constructor(fx: number, fy: number, cx: number, cy: number, width: number, height: number);
  readonly fx: number;
  readonly fy: number;
  readonly cx: number;
  readonly cy: number;
  readonly width: number;
  readonly height: number;
  static fromFocal(width: number, height: number, focalPx: number, cx?: number | null, cy?: number | null): Intrinsics;
  static fromFov(width: number, height: number, hfovDeg?: number): Intrinsics;
  readonly matrix: Mat3;
  /** camera-frame points (N x 3 flat, cm) -> pixels (N x 2 flat) */
  project(pointsCm: ArrayLike<number>): Float64Array;
  /** pixels (N x 2 flat) -> rays with z = 1 (N x 3 flat) */
  rays(pixels: ArrayLike<number>): Float64Array;
}

// ---- face model ----
export declare const DEFAULT_FACE_GEOMETRY_URL: string;
export declare class FaceModel {
  constructor(vertices: Float64Array, uv: Float64Array, triangles: Int32Array, procrustesIds: Int32Array, procrustesWeights: Float64Array);
  /** 468 x 3 flat, head frame (x subject's left, y down, z into the head), cm */
  readonly vertices: Float64Array;
  readonly uv: Float64Array;
  readonly triangles: Int32Array;
  readonly procrustesIds: Int32Array;
  readonly procrustesWeights: Float64Array;
  static fromJSON(doc: unknown): FaceModel;
  static load(url?: string): Promise<FaceModel>;
}

// ---- eye state ----
export declare function eyeAspectRatio(landmarksPx: LandmarksInput): [number, number];
export declare function eyeState(ears: [number, number], threshold?: number): 'open' | 'closed';

// ---- head pose ----
export declare class MeasurementError extends RangeError {}
export interface FaceReconstruction {
  R: Mat3;
  tCm: Vec3;
  scale: number;
  faceOriginCm: Vec3;
  eyeCentersCm: { right: Vec3; left: Vec3 };
  /** 478 x 3 flat, camera frame, cm */
  landmarksCm: Float64Array;
  faceWidthCm: number;
  frameFaceWidthCm: number;
  irisDiameterPx: number;
  depthIterations: number;
  distanceCm: number;
}
export declare function weightedProcrustes(src: ArrayLike<number> | number[][], dst: ArrayLike<number> | number[][], w: ArrayLike<number>): [Mat3, number, Vec3];
export declare function unitDepthCloud(landmarksPx: LandmarksInput, intr: Intrinsics): Float64Array;
export declare function irisDiameter(points: ArrayLike<number>, dim?: number): number;
export declare function faceWidthFromIris(cloud: ArrayLike<number>): number;
export declare function refineDepth(
  metricShape: ArrayLike<number>, observedPx: ArrayLike<number>, noseRay: ArrayLike<number>, intr: Intrinsics,
  z0?: number, stepCap?: number, tol?: number, maxIter?: number,
): [number, number];
export declare function eulerAnglesDeg(R: Mat3): [number, number, number];
export declare function rotationFromEulerDeg(yaw: number, pitch: number, roll: number): Mat3;
export declare class FaceScaleEstimator {
  constructor(window?: number, maxAngleDeg?: number, widthRangeCm?: readonly number[]);
  offer(widthCm: number, R: Mat3, eyesOpen?: boolean): boolean;
  value(): number | null;
  reset(): void;
  readonly length: number;
}
export declare function reconstructFace(landmarksPx: LandmarksInput, intr: Intrinsics, faceModel: FaceModel, faceWidthCm?: number | null): FaceReconstruction;

// ---- eye patch ----
export declare const PATCH_H: number;
export declare const PATCH_W: number;
export declare function eyePatchCornersCm(recon: FaceReconstruction): Vec3[];
export declare function eyePatchHomography(recon: FaceReconstruction, intr: Intrinsics): Mat3;
export declare function homographyFromPoints(src: ArrayLike<number>, dst: ArrayLike<number>): Mat3;
/** 128 x 512 x 3 RGB, bit-exact with cv2.warpPerspective(INTER_LINEAR, BORDER_CONSTANT 0) */
export declare function warpEyePatch(image: RGBImage, H: Mat3, out?: Uint8Array): Uint8Array;
export declare function patchToRGBA(patch: Uint8Array): Uint8ClampedArray;

// ---- screen ----
export declare class Screen {
  constructor(opts?: { widthCm?: number; heightCm?: number; widthPx?: number; heightPx?: number; cameraOffsetCm?: number });
  readonly widthCm: number;
  readonly heightCm: number;
  readonly widthPx: number;
  readonly heightPx: number;
  readonly cameraOffsetCm: number;
  normToCm(norm: Vec2): Vec2;
  cmToNorm(cm: Vec2): Vec2;
  normToPx(norm: Vec2): Vec2;
  pxToNorm(px: Vec2): Vec2;
  normToCamera(norm: Vec2): Vec3;
  cameraToNorm(pointCm: ArrayLike<number>): Vec2;
  rayToNorm(originCm: ArrayLike<number>, direction: ArrayLike<number>): Vec2;
}
export declare function angularErrorDeg(errCm: number, distanceCm: number): number;

// ---- per-frame geometry ----
export declare const EYE_FEATURE_NAMES: readonly string[];
export interface FrameFeatures {
  status: 'ok' | 'no_face' | 'too_small';
  face: boolean;
  numFaces: number;
  eyeState: 'open' | 'closed' | null;
  ear: [number, number] | null;
  recon: FaceReconstruction | null;
  patchHomography: Mat3 | null;
  eyePatch: Uint8Array | null;
  eyeFeatures: Float64Array | null;
  message: string;
}
export declare function irisOffsets(landmarksPx: LandmarksInput): Float64Array;
export declare class FrameGeometry {
  constructor(intrinsics: Intrinsics, faceModel: FaceModel, earThreshold?: number, scaleEstimator?: FaceScaleEstimator | null);
  readonly intrinsics: Intrinsics;
  readonly faceModel: FaceModel;
  readonly scale: FaceScaleEstimator;
  process(landmarksPx: LandmarksInput | null, imageRgb?: RGBImage | null, numFaces?: number | null): FrameFeatures;
}

// ---- small linear algebra and array helpers ----
export declare function jacobiEigenSymmetric(A: number[][], opts?: { tol?: number; maxSweeps?: number }): { values: number[]; vectors: number[][] };
export declare function quaternionToMatrix(w: number, x: number, y: number, z: number): Mat3;
export declare function asLandmarks(landmarksPx: LandmarksInput): Float64Array;
export declare function asPoints(points: ArrayLike<number> | ArrayLike<number>[], dim?: number): Float64Array;

// ---- the tracker (web/src/tracker/) ----
export type GazeState = 'ok' | 'blink' | 'noFace' | 'uncalibrated';
export interface HeadPose {
  yawDeg: number; pitchDeg: number; rollDeg: number;
  /** head -> camera rotation, row-major (9) */
  R: number[];
  /** midpoint of the eye centres, camera frame, cm */
  faceOriginCm: [number, number, number];
}
export interface GazeSample {
  /** ms (the source video's media time when it has one) */
  t: number;
  /** normalised point of gaze in [-0.5, 0.5], +x right, +y down; null unless state is 'ok' */
  x: number | null;
  y: number | null;
  /** px from the screen's top-left; null unless state is 'ok' */
  xPx: number | null;
  yPx: number | null;
  state: GazeState;
  headPose: HeadPose | null;
  faceDistanceCm: number | null;
  fixationId: number | null;
  /** heuristic in [0, 1]; 0 unless state is 'ok' */
  confidence: number;
}
export declare const GAZE_STATES: readonly GazeState[];
export declare function makeGazeSample(f: {
  t: number; state: GazeState; x?: number | null; y?: number | null;
  screen: { widthPx: number; heightPx: number }; headPose?: HeadPose | null;
  faceDistanceCm?: number | null; fixationId?: number | null; confidence?: number;
}): GazeSample;
export declare function gazeConfidence(ear: [number, number] | null, earThreshold: number, pose: HeadPose | null): number;
export declare function headPoseFrom(R: number[][], faceOriginCm: ArrayLike<number>): HeadPose;

export interface OneEuroOptions {
  /** cutoff while still, Hz (default 1.0) */ minCutoffHz?: number;
  /** cutoff increase per normalised-unit/s (default 3.0) */ beta?: number;
  /** cutoff of the speed estimate, Hz (default 1.0) */ dCutoffHz?: number;
  /** restart after a gap longer than this, ms (default 250) */ resetAfterMs?: number;
}
export declare const ONE_EURO_DEFAULTS: Readonly<Required<OneEuroOptions>>;
export declare function smoothingAlpha(fcHz: number, dtS: number): number;
export declare class OneEuroFilter {
  constructor(options?: OneEuroOptions);
  readonly options: Readonly<Required<OneEuroOptions>>;
  reset(): void;
  filter(tMs: number, x: ArrayLike<number>): number[];
}

export interface FixationOptions {
  /** I-VT threshold, deg/s (default 30) */ velocityThresholdDegS?: number;
  /** shortest reported fixation, ms (default 60) */ minDurationMs?: number;
  /** longer gaps end a fixation, ms (default 75) */ maxGapMs?: number;
  /** face distance when a sample has none, cm (default 60) */ defaultDistanceCm?: number;
}
export interface FixationEvent {
  type: 'start' | 'end'; id: number; t: number; startMs: number; durationMs: number;
  x: number; y: number; samples: number;
}
export declare const FIXATION_DEFAULTS: Readonly<Required<FixationOptions>>;
export declare function angularVelocityDegS(a: [number, number], b: [number, number], dtMs: number, distanceCm: number, screen: Screen): number;
export declare class FixationDetector {
  constructor(options?: FixationOptions, screen?: Screen);
  readonly currentId: number | null;
  push(tMs: number, x: number | null, y: number | null, distanceCm?: number | null): { fixationId: number | null; events: FixationEvent[] };
  flush(): FixationEvent[];
  reset(): void;
}

export interface ErrorFigures { cm: number | null; deg: number | null; px: number | null }
export interface PointReport {
  target: [number, number]; samples: number; valid: number; centroid: [number, number] | null; dataLossPct: number;
  /** mean offset of each sample from the target */
  accuracy: ErrorFigures;
  /** RMS sample to sample */
  precision: ErrorFigures;
  /** RMS distance from the centroid */
  precisionSd: ErrorFigures;
}
export interface ValidationReport {
  points: PointReport[];
  overall: { accuracy: ErrorFigures; precision: ErrorFigures; precisionSd: ErrorFigures; dataLossPct: number; samples: number; valid: number };
}
export declare function validationMetrics(
  points: { target: [number, number]; samples: Pick<GazeSample, 'state' | 'x' | 'y' | 'faceDistanceCm'>[] }[],
  screen: { widthCm: number; heightCm: number; widthPx: number; heightPx: number },
  opts?: { defaultDistanceCm?: number },
): ValidationReport;
export declare function targetGrid(n: 5 | 9, margin?: number): [number, number][];

export interface CalibrationOptions {
  bufferMs?: number; /** and at most this many frames (3000) */ maxBufferFrames?: number; maxHeadSpeedCmS?: number; maxHeadRotDegS?: number; maxSamplesPerPoint?: number;
  clickWindowMs?: number; clickTtlMs?: number; clickCap?: number;
  /** fixation check: largest |binocular iris offset - window median|, eye widths (0.06) */
  maxIrisDeviation?: number;
}
export interface FrameRecord {
  t: number; usable: boolean; faceOriginCm: [number, number, number] | null;
  anglesDeg: [number, number, number] | null; payload?: unknown; still?: boolean;
  iris?: [number, number] | null;
}
export interface CalibrationPoint { target: [number, number]; records: FrameRecord[]; source: 'window' | 'click'; t: number }
export declare const CALIBRATION_DEFAULTS: Readonly<Required<CalibrationOptions>>;
export declare class CalibrationCollector {
  constructor(options?: CalibrationOptions);
  addFrame(rec: FrameRecord): FrameRecord;
  samplesIn(fromMs: number, toMs: number): FrameRecord[];
  addCalibrationPoint(target: [number, number], fromMs: number, toMs: number): CalibrationPoint;
  addClick(target: [number, number], tMs: number): CalibrationPoint;
  activePoints(nowMs: number): CalibrationPoint[];
  clearPoints(): void;
}

export interface FrameSummary {
  status: 'ok' | 'no_face' | 'too_small'; eyeState: 'open' | 'closed' | null; ear: [number, number] | null;
  R: number[][] | null; faceOriginCm: [number, number, number] | null;
}
export interface PipelineOptions { smoothing?: OneEuroOptions | false; fixation?: FixationOptions; earThreshold?: number }
export declare class GazePipeline {
  constructor(screen: Screen, options?: PipelineOptions);
  step(tMs: number, frame: FrameSummary, rawPog: [number, number] | null): { sample: GazeSample; events: FixationEvent[] };
  reset(): FixationEvent[];
}

export interface NamedWeight { name: string; shape: number[]; data: Float32Array }
/** The residual after gain and offset read from the frame's embedding: offset + (e - mean) W (weights D x 2, row-major). */
export interface EmbeddingReadout { mean: Float64Array | number[]; weights: Float64Array | number[]; offset: [number, number] }
/** Inverse of the head's measured mean response (card output_correction.response_map): knots per axis [x, y], increasing; piecewise linear between them, slope 1 beyond. */
export interface ResponseMap { pred: [number[], number[]]; target: [number[], number[]] }
/** Per-axis correction after the head steps: corrected = p + gain (p - meanP) + offset (model output space), plus the embedding readout when the card has embedding_ridge; with the card's response_map, p is first mapped through it. */
export interface OutputCorrection { meanP: [number, number]; gain: [number, number]; offset: [number, number]; readout?: EmbeddingReadout | null; response?: ResponseMap | null }
export interface AdaptResult { samples: number; steps: number; learningRate: number; startLoss: number; finalLoss: number; ms: number; correction: OutputCorrection | null }
export declare function checkCard(card: unknown): object;
/** The head's second input: R row-major (9), faceOriginCm / scaleCm (3), then (models whose card has
 * input_normalisation.eye_features) the eye features as (value - mean) / std: 12 or 18 values. */
export declare function poseVector(R: number[][], faceOriginCm: ArrayLike<number>, scaleCm: number,
  eyeFeatures?: ArrayLike<number> | null, eyeNorm?: { mean: Float32Array; std: Float32Array } | null): Float32Array;
export declare class GazeModel {
  static load(tf: unknown, src: { baseUrl?: string; card?: object; encoder?: unknown; head?: unknown; fetch?: typeof fetch }): Promise<GazeModel>;
  readonly personalised: boolean;
  readonly poseScaleCm: number;
  /** mean and std of the eye features the head input carries; null when it takes none */
  readonly eyeNorm: { mean: Float32Array; std: Float32Array } | null;
  /** FrameGeometry's head-pose method for this model's inputs (card geometry.head_pose_method; default 'paper') */
  readonly headPoseMethod: 'paper' | 'perspective';
  /** this model's head input for one frame (poseVector with the card's scales) */
  headInput(R: number[][], faceOriginCm: ArrayLike<number>, eyeFeatures?: ArrayLike<number> | null): Float32Array;
  embed(patch: Uint8Array | Uint8ClampedArray): Float32Array;
  predict(embedding: Float32Array, pose: Float32Array): [number, number];
  adapt(samples: { embedding: Float32Array; pose: Float32Array; target: [number, number] }[]): AdaptResult;
  getHeadWeights(): NamedWeight[];
  /** the output correction fitted by adapt() (null: uncalibrated, or the card has none) */
  readonly correction: OutputCorrection | null;
  setHeadWeights(weights: NamedWeight[], personalised?: boolean, correction?: OutputCorrection | null): void;
  resetHead(): void;
  dispose(): void;
}

export interface TrackerOptions {
  /** one URL prefix for every asset (the package's web/dist/ layout: tracker_worker.js, landmark_worker.js,
   * face_geometry.json, landmarks/, models/blazegaze/, tfjs-backend-wasm/, onnxruntime-web/, face_mesh/); explicit asset options win.
   * Workers on another origin are started through a same-origin blob (the host must send CORS headers). Default null */
  assetBase?: string | URL | null;
  /** BlazeGaze export directory (default '/models/blazegaze/'); null: no model, gaze stays 'uncalibrated' */
  modelUrl?: string | null;
  /** default '/static/tracker_worker.js' */ workerUrl?: string;
  /** default '/vendor/face_mesh/' */ faceMeshBase?: string;
  /** default '/assets/face_geometry.json' */ faceGeometryUrl?: string;
  /** default '/vendor/tfjs-backend-wasm/' */ tfjsWasmBase?: string;
  /** TF.js backend in the worker (default 'wasm') */ backend?: 'wasm' | 'webgl' | 'cpu';
  /** default 34 x 19 cm, window.screen px, camera 1 cm above the top edge */
  screen?: { widthCm?: number; heightCm?: number; widthPx?: number; heightPx?: number; cameraOffsetCm?: number };
  /** getUserMedia video constraints (default {width: 640, height: 480, facingMode: 'user'}) */ camera?: MediaTrackConstraints;
  /** focal length in px (default null: from hfovDeg) */ focalPx?: number | null;
  /** default 60 */ hfovDeg?: number;
  /** One Euro options, or false to disable */ smoothing?: OneEuroOptions | false;
  fixation?: FixationOptions;
  calibration?: CalibrationOptions;
  /** clicks add calibration points (default false) */ clickstream?: boolean;
  /** default 0.2 */ earThreshold?: number;
  /** default 'default' */ userId?: string;
  /** default null: camera label and resolution */ deviceId?: string | null;
  /** GazeSamples kept for validationReport(), ms (default 120000) */ historyMs?: number;
  /** ...and at most this many (default 10000) */ historyMax?: number;
  /** where face landmarks run (default 'auto': cpu where WebGL is missing or software, else face_mesh) */ landmarks?: LandmarkChoice;
  /** the bundled CPU landmark worker (default '/static/landmark_worker.js') */ landmarkWorkerUrl?: string;
  /** the CPU path's detector and mesh models (default '/assets/landmarks/') */ landmarkModelBase?: string;
  /** onnxruntime-web's files, the CPU path's mesh runtime (default '/vendor/onnxruntime-web/') */ ortBase?: string;
  /** where the CPU path's mesh runs (default 'auto': onnxruntime-web, TF.js when it cannot start) */ meshRuntime?: 'auto' | 'onnx' | 'tfjs';
  /** onnxruntime-web threads of that mesh (default 'auto': 2 on a cross-origin isolated page with 4+ logical cores, else 1); more than 1 needs such a page (webeyetrack serve isolates its pages by default) */ meshThreads?: 'auto' | number;
  /** every result carries the frame's features (onResult; default false) */ features?: boolean;
  /** frames over which lastTimings' latency p50 / p95 are taken (default 120) */ statsWindow?: number;
  /** hold the newest frame offered while landmarks run (FrameLoop's holdInput); null (default): 'adaptive' for the CPU landmark path, false on the main thread */ holdInput?: boolean | 'adaptive' | null;
}
export declare const TRACKER_DEFAULTS: Readonly<Required<TrackerOptions>>;

// ---- one worker protocol (web/src/rpc.js) ----
export interface RpcClient {
  call(type: string, fields?: object, transfer?: Transferable[]): Promise<any>;
  close(reason?: Error): void;
  readonly pending: number;
  readonly failure: Error | null;
}
export declare function createRpc(worker: Worker | MessagePort, options?: { name?: string }): RpcClient;
export declare function serveRpc(scope: any, handlers: Record<string, (fields: any) => any>): () => void;
export declare function withTransfer<T>(value: T, transfer: Transferable[]): { value: T };

// ---- the one tracker result (web/src/tracker/result.js; Python: webeyetrack/tracker/result.py) ----
export interface FrameTimings { geometry: number; eyePatch: number; model: number }
export interface ResultFeatures {
  status: 'ok' | 'no_face' | 'too_small'; message: string; numFaces: number;
  eyeState: 'open' | 'closed' | null; ear: [number, number] | null;
  /** 478*3 (u, v, z*width) px */ landmarksPx: Float64Array | null;
  /** head -> camera, row-major (9) */ R: number[] | null;
  faceOriginCm: [number, number, number] | null; distanceCm: number | null; faceWidthCm: number | null;
  /** TL, TR, BR, BL (u, v) px */ eyePatchCornersPx: number[] | null;
  /** 128 x 512 x 3 RGB */ eyePatch: Uint8Array | null;
  eyeFeatures: Float64Array | null;
  /** mean luma 0-255 in the landmarks' box */ faceLuma: number | null;
}
export interface TrackerResult { sample: GazeSample; events: FixationEvent[]; features: ResultFeatures | null; timings: FrameTimings }
/** Everything after the landmarks (the twin of Python's webeyetrack.tracker.Tracker); runs in the tracker worker or in Node. */
export declare class Tracker {
  constructor(faceModel: FaceModel, screen: Screen, model: GazeModel | null, options?: { smoothing?: OneEuroOptions | false; fixation?: FixationOptions; calibration?: CalibrationOptions; earThreshold?: number });
  configure(intrinsics: { fx: number; fy: number; cx: number; cy: number; width: number; height: number }): void;
  process(tMs: number, landmarksPx: Float64Array | null, image: RGBImage | null, numFaces?: number, options?: { features?: boolean }): TrackerResult;
  addCalibrationPoint(target: [number, number], fromMs: number, toMs: number, adapt?: boolean): { samples: number; points: number; adapt: AdaptResult | null };
  addClick(target: [number, number], tMs: number, adapt?: boolean): { samples: number; points: number; adapt: AdaptResult | null };
  personalise(nowMs: number): AdaptResult | null;
  resetCalibration(): void;
  dispose(): void;
}

// ---- the pipelined frame loop and its landmark stage ----
export type LandmarkChoice = 'auto' | 'face_mesh' | 'cpu';
export declare const LANDMARK_CHOICES: readonly LandmarkChoice[];
export interface LandmarkOutput {
  result: LandmarkResult;
  /** the same bitmap (main-thread stage) ... */ bitmap: ImageBitmap | null;
  /** ... or the frame's RGBA pixels (a worker stage; the bitmap is then consumed) */ pixels: { data: Uint8ClampedArray; width: number; height: number } | null;
  ms: number;
}
export interface LandmarkStage { where: 'main' | 'worker'; backend: string; detect(bitmap: ImageBitmap, tMs: number): Promise<LandmarkOutput>; close(): void; /** why 'auto' fell back to face_mesh */ fallback?: string }
export declare function createLandmarkStage(opts: { landmarks?: LandmarkChoice; faceMeshBase?: string; taskModelUrl?: string | null; maxFaces?: number; landmarkWorkerUrl?: string; landmarkModelBase?: string; tfjsWasmBase?: string; ortBase?: string; meshRuntime?: 'auto' | 'onnx' | 'tfjs'; meshThreads?: 'auto' | number }): Promise<LandmarkStage>;
export interface Percentiles { p50: number | null; p95: number | null; count: number }
export interface LoopTimings {
  capture: number; landmarks: number; wait: number; worker: number; geometry: number; eyePatch: number; model: number;
  /** capture to result of this frame, ms */ total: number;
  /** capture to result over the last statsWindow frames */ latency: Percentiles;
  dropped: number;
}
export interface LoopStats {
  frames: number; dropped: number; drops: { landmarksBusy: number; superseded: number }; failed: number;
  latency: Percentiles; stages: Record<'capture' | 'landmarks' | 'wait' | 'worker' | 'geometry' | 'eyePatch' | 'model', Percentiles>;
}
export declare class FrameLoop {
  constructor(o: {
    landmarks: LandmarkStage; process: (frame: any) => Promise<TrackerResult>;
    deliver: (result: TrackerResult, timings: LoopTimings) => void; now?: () => number; window?: number; onError?: (err: unknown) => void;
    /** hold the newest frame offered while the landmark stage is busy (default: 'adaptive' for a worker stage, false on the main thread); 'adaptive': only while the stage keeps up with the camera */ holdInput?: boolean | 'adaptive';
  });
  readonly frames: number;
  readonly dropped: number;
  readonly lastTimings: LoopTimings | null;
  offer(capture: () => ImageBitmap | Promise<ImageBitmap>, tMs: number, captureMs?: number): boolean;
  step(capture: () => ImageBitmap | Promise<ImageBitmap>, tMs: number): Promise<TrackerResult>;
  drain(): Promise<void>;
  stats(): LoopStats;
}
export interface CalibrationResult { points: { target: [number, number]; samples: number }[]; adapt: AdaptResult }
export declare class WebEyeTrack {
  static create(options?: TrackerOptions): Promise<WebEyeTrack>;
  readonly status: 'idle' | 'running' | 'paused' | 'stopped' | 'disposed';
  readonly info: { backend: string; model: { name: string; testFixture: boolean; embeddingDim: number } | null; landmarks: { where: 'main' | 'worker'; backend: string } };
  readonly screen: Screen;
  readonly lastSample: GazeSample | null;
  /** per-stage times of the last frame, its capture-to-sample latency, and latency p50 / p95 over the last statsWindow frames */
  readonly lastTimings: LoopTimings | null;
  readonly video: HTMLVideoElement | null;
  stats(): LoopStats & { fps: number };
  readonly fps: number;
  readonly frames: number;
  readonly dropped: number;
  start(source?: MediaStream | HTMLVideoElement): Promise<void>;
  /** process one frame now (step through a recorded video); tMs strictly increasing */
  processFrame(source: HTMLVideoElement | HTMLCanvasElement | HTMLImageElement | ImageBitmap | OffscreenCanvas, tMs: number): Promise<GazeSample>;
  pause(): void;
  resume(): void;
  stop(): Promise<void>;
  dispose(): Promise<void>;
  onGaze(cb: (sample: GazeSample) => void): () => void;
  onFixation(cb: (event: FixationEvent) => void): () => void;
  /** every frame's TrackerResult (features only with the features option) */
  onResult(cb: (result: TrackerResult, timings: LoopTimings) => void): () => void;
  calibrate(opts?: { points?: 5 | 9; dotMs?: number; settleMs?: number; margin?: number; container?: HTMLElement }): Promise<CalibrationResult>;
  addCalibrationPoint(target: [number, number] | { x: number; y: number }, window: { fromMs: number; toMs: number; adapt?: boolean }):
    Promise<{ samples: number; points: number; adapt: AdaptResult | null }>;
  /** @deprecated the old name of addCalibrationPoint */
  addCalibrationSample(target: [number, number] | { x: number; y: number }, window: { fromMs: number; toMs: number }):
    Promise<{ samples: number; points: number; adapt: AdaptResult | null }>;
  /** personalise on every calibration point now (after addCalibrationPoint with adapt: false) */
  personalise(tMs?: number): Promise<AdaptResult | null>;
  addClick(clientX: number, clientY: number): Promise<{ samples: number; points: number; adapt: AdaptResult | null }>;
  resetCalibration(): Promise<void>;
  validate(opts?: { points?: 5 | 9; dotMs?: number; settleMs?: number; margin?: number; container?: HTMLElement }): Promise<ValidationReport>;
  validationReport(windows: { target: [number, number]; fromMs: number; toMs: number }[]): ValidationReport;
  saveCalibration(): Promise<string>;
  loadCalibration(): Promise<boolean>;
  clearCalibration(): Promise<void>;
  memory(): Promise<{ numTensors: number; numBytes: number; jsHeapBytes: number | null }>;
}

// The `constants` and `landmarkIds` namespaces are appended by web/build.mjs.

// ---- asset location (web/src/assets.js) ----
/** option name -> path under assetBase */
export declare const ASSET_LAYOUT: Readonly<{
  workerUrl: string; landmarkWorkerUrl: string; faceGeometryUrl: string; landmarkModelBase: string;
  modelUrl: string; tfjsWasmBase: string; ortBase: string; faceMeshBase: string;
}>;
/** absolute URL of every asset under base (relative bases against pageUrl, default location.href) */
export declare function assetUrls(base: string | URL, pageUrl?: string): Record<keyof typeof ASSET_LAYOUT, string>;
/** a module Worker for a script on any origin (cross-origin through a same-origin blob that imports it) */
export declare function openModuleWorker(url: string | URL, name?: string): Worker;
