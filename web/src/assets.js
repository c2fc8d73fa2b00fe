// Where the browser library finds its run-time files, and how it starts its Web Workers from
// wherever they are hosted.
//
// With the `assetBase` option every asset is found under one URL prefix laid out as the package's
// `web/dist/` folder (the "asset kit", see web/README.md "Self-hosting"):
//
//   tracker_worker.js, landmark_worker.js, chunks/   the bundled workers (and the code they share)
//   face_geometry.json                               MediaPipe's canonical face (prebuilt)
//   landmarks/                                       the CPU landmark path's detector and mesh models
//   models/blazegaze/                                BlazeGaze (model_card.json, encoder/, head/)
//   tfjs-backend-wasm/                               TF.js's wasm binaries
//   onnxruntime-web/                                 onnxruntime-web's wasm module (the CPU path's mesh)
//   face_mesh/                                       @mediapipe/face_mesh's files (copied by the deployer)
//
// Without it the defaults are the routes of `webeyetrack serve` (/static/, /assets/, /vendor/, /models/).

/** Option name -> path under `assetBase`. */
export const ASSET_LAYOUT = Object.freeze({
  workerUrl: 'tracker_worker.js',
  landmarkWorkerUrl: 'landmark_worker.js',
  faceGeometryUrl: 'face_geometry.json',
  landmarkModelBase: 'landmarks/',
  modelUrl: 'models/blazegaze/',
  tfjsWasmBase: 'tfjs-backend-wasm/',
  ortBase: 'onnxruntime-web/',
  faceMeshBase: 'face_mesh/',
});

/**
 * The absolute URL of every asset under `base` (a directory URL; relative ones are taken against
 * the page, e.g. '/webeyetrack/').
 * @param {string | URL} base
 * @param {string} [pageUrl]  what relative bases resolve against [location.href]
 * @returns {Record<keyof typeof ASSET_LAYOUT, string>}
 */
export function assetUrls(base, pageUrl = globalThis.location?.href) {
  let dir = String(base);
  if (!dir.endsWith('/')) dir += '/';
  let root;
  try {
    root = new URL(dir, pageUrl);
  } catch {
    throw new RangeError(`assetBase must be a URL (absolute, or relative to the page), got ${base}`);
  }
  return /** @type {any} */ (Object.fromEntries(Object.entries(ASSET_LAYOUT).map(([k, rel]) => [k, new URL(rel, root).href])));
}

/**
 * A module Web Worker running the script at `url`, also when that script is on another origin
 * (a CDN-like asset host): browsers only start same-origin worker scripts, so a cross-origin one is
 * started from a same-origin blob whose only line imports it (the host must send CORS headers, as
 * for any cross-origin module). The worker then resolves its own imports against the real URL;
 * every URL the library sends it is absolute.
 * @param {string | URL} url
 * @param {string} [name]  the worker's name (devtools)
 * @returns {Worker}
 */
export function openModuleWorker(url, name = undefined) {
  const here = globalThis.location?.href;
  const abs = new URL(String(url), here);
  if (!here || abs.origin === new URL(here).origin || abs.protocol === 'blob:' || abs.protocol === 'data:') {
    return new Worker(abs.href, { type: 'module', name });
  }
  const blob = new Blob([`import ${JSON.stringify(abs.href)};\n`], { type: 'text/javascript' });
  const blobUrl = URL.createObjectURL(blob);
  const worker = new Worker(blobUrl, { type: 'module', name });
  // The blob is read when the worker starts; revoke it once the worker's first event is possible.
  setTimeout(() => URL.revokeObjectURL(blobUrl), 60000);
  return worker;
}
