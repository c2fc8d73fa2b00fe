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

// ---- geometry in a Web Worker ----
export interface GeometryWorker {
  process(landmarksPx: Float64Array | null, image?: RGBImage | null, numFaces?: number | null): Promise<FrameFeatures>;
  reset(): void;
  terminate(): void;
}
export declare function createGeometryWorker(options: {
  workerUrl?: string | URL;
  intrinsics: { fx: number; fy: number; cx: number; cy: number; width: number; height: number };
  faceGeometryUrl?: string;
  earThreshold?: number;
}): Promise<GeometryWorker>;

// ---- small linear algebra and array helpers ----
export declare function jacobiEigenSymmetric(A: number[][], opts?: { tol?: number; maxSweeps?: number }): { values: number[]; vectors: number[][] };
export declare function quaternionToMatrix(w: number, x: number, y: number, z: number): Mat3;
export declare function asLandmarks(landmarksPx: LandmarksInput): Float64Array;
export declare function asPoints(points: ArrayLike<number> | ArrayLike<number>[], dim?: number): Float64Array;

// The `constants` and `landmarkIds` namespaces are appended by web/build.mjs.
