// The landmark stage of the frame loop: where the face landmarks of a frame are computed. The loop
// (frame_loop.js) only sees this interface, so landmarks can run on the main thread or in a worker.
//
//   options.landmarks  'auto' | 'face_mesh' | 'cpu'
//     face_mesh  @mediapipe/face_mesh (WebGL) on the main thread: it needs a DOM (it inserts
//                <script> elements and a WebGL <canvas>), so it cannot run in a worker
//     cpu        MediaPipe's face mesh pipeline on TF.js wasm in a worker (landmark_worker.js,
//                landmarks/cpu_landmarker.js): the same landmarks as Python's FaceMesh, no WebGL
//     auto       cpu where WebGL is missing or software-rendered (SwiftShader, llvmpipe: the
//                face_mesh build then runs its models on the CPU through WebGL, ~8x slower than
//                the wasm path), face_mesh on a hardware GPU
// createLandmarkStage(options) is the one factory: a new implementation is added here.

import { createFaceLandmarker } from '../landmarks.js';
import { createWorkerLandmarkStage } from '../landmarks/worker_stage.js';

/**
 * @typedef {Object} LandmarkOutput
 * @property {import('../landmarks.js').LandmarkResult} result
 * @property {ImageBitmap | null} bitmap  the same bitmap (a main-thread stage) for the tracker worker...
 * @property {{data: Uint8ClampedArray, width: number, height: number} | null} pixels  ...or the frame's RGBA
 *   pixels (a worker stage that already read them; the bitmap is then consumed)
 * @property {number} ms  time in the stage
 *
 * @typedef {Object} LandmarkStage
 * @property {'main' | 'worker'} where
 * @property {string} backend  e.g. 'face_mesh' | 'cpu' | 'tasks-vision'
 * @property {(bitmap: ImageBitmap, tMs: number) => Promise<LandmarkOutput>} detect
 * @property {() => void} close
 * @property {string} [fallback]  why 'auto' fell back to face_mesh (the CPU path did not start)
 *
 * @typedef {'auto' | 'face_mesh' | 'cpu'} LandmarkChoice
 *
 * @typedef {Object} LandmarkStageOptions
 * @property {LandmarkChoice} [landmarks='auto']
 * @property {string} [faceMeshBase]  @mediapipe/face_mesh files
 * @property {string | null} [taskModelUrl]  a tasks-vision .task model: face_mesh is replaced by tasks-vision
 * @property {number} [maxFaces=2]
 * @property {string} [landmarkWorkerUrl]  the bundled landmark worker ('cpu')
 * @property {string} [landmarkModelBase]  URL prefix of the CPU path's graph models ('cpu')
 * @property {string} [tfjsWasmBase]  TF.js wasm binaries ('cpu')
 * @property {string} [ortBase]  onnxruntime-web's files: the mesh's runtime ('cpu')
 * @property {'auto' | 'onnx' | 'tfjs'} [meshRuntime='auto']  where the CPU path's mesh runs ('cpu')
 * @property {'auto' | number} [meshThreads='auto']  onnxruntime-web threads of that mesh ('cpu')
 */

/** Renderer strings of software WebGL implementations. */
const SOFTWARE_GL = /swiftshader|llvmpipe|softpipe|software|basic render|mesa offscreen/i;

/**
 * The WebGL renderer of this browser, or null without WebGL.
 * @returns {string | null}
 */
export function webglRenderer() {
  try {
    const canvas = typeof OffscreenCanvas === 'function' ? new OffscreenCanvas(1, 1) : globalThis.document?.createElement('canvas');
    const gl = /** @type {any} */ (canvas?.getContext('webgl2') ?? canvas?.getContext('webgl'));
    if (!gl) return null;
    const ext = gl.getExtension('WEBGL_debug_renderer_info');
    const renderer = String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER) ?? '');
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return renderer;
  } catch {
    return null;
  }
}

/**
 * Whether WebGL here is missing or runs on the CPU.
 * @param {string | null} renderer  from webglRenderer()
 */
export function isSoftwareGL(renderer) {
  return renderer === null || renderer === '' || SOFTWARE_GL.test(renderer);
}

export const LANDMARK_CHOICES = Object.freeze(['auto', 'face_mesh', 'cpu']);

/**
 * Which implementation a choice means on this machine.
 * @param {LandmarkChoice} choice
 * @returns {'face_mesh' | 'cpu'}
 */
export function resolveLandmarkChoice(choice) {
  if (!LANDMARK_CHOICES.includes(choice)) throw new RangeError(`landmarks must be one of ${LANDMARK_CHOICES.join(', ')}, got ${choice}`);
  if (choice === 'auto') return isSoftwareGL(webglRenderer()) ? 'cpu' : 'face_mesh';
  return choice;
}

/**
 * The landmark stage for these options.
 * @param {LandmarkStageOptions} opts
 * @returns {Promise<LandmarkStage>}
 */
export async function createLandmarkStage(opts) {
  const choice = opts.landmarks ?? 'auto';
  const which = resolveLandmarkChoice(choice);
  if (which === 'face_mesh') return createMainThreadLandmarkStage(opts);
  const cpu = () => createWorkerLandmarkStage({
    landmarkWorkerUrl: opts.landmarkWorkerUrl ?? '/static/landmark_worker.js',
    landmarkModelBase: opts.landmarkModelBase ?? '/assets/landmarks/',
    tfjsWasmBase: opts.tfjsWasmBase ?? '/vendor/tfjs-backend-wasm/',
    ortBase: new URL(opts.ortBase ?? '/vendor/onnxruntime-web/', globalThis.location?.href).href,
    meshRuntime: opts.meshRuntime ?? 'auto',
    meshThreads: opts.meshThreads ?? 'auto',
  });
  if (choice === 'cpu') return cpu();
  // 'auto': a CPU path that cannot start (its models or worker not deployed) falls back to
  // face_mesh, slower here but working; the reason is kept in the stage's `fallback`.
  try {
    return await cpu();
  } catch (err) {
    console.warn(`WebEyeTrack: the CPU landmark path did not start (${err?.message ?? err}); using face_mesh`);
    const stage = await createMainThreadLandmarkStage(opts);
    return { ...stage, fallback: String(err?.message ?? err) };
  }
}

/**
 * Landmarks on the main thread with createFaceLandmarker (face_mesh, or tasks-vision with a .task
 * model); the bitmap goes on to the tracker worker untouched.
 * @param {LandmarkStageOptions} opts
 * @returns {Promise<LandmarkStage>}
 */
export async function createMainThreadLandmarkStage(opts) {
  const landmarker = await createFaceLandmarker({ assetBase: opts.faceMeshBase, taskModelUrl: opts.taskModelUrl ?? null, maxFaces: opts.maxFaces ?? 2 });
  return {
    where: 'main',
    backend: landmarker.backend,
    async detect(bitmap) {
      const t0 = performance.now();
      const result = await landmarker.detect(bitmap);
      return { result, bitmap, pixels: null, ms: performance.now() - t0 };
    },
    close: () => landmarker.close(),
  };
}
