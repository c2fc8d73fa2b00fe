// Build the browser bundles with esbuild (no CDN: every runtime asset is served by our server).
//
//   node web/build.mjs            # writes web/dist/
//   node web/build.mjs --watch    # rebuild on change
//
// Outputs (ES modules, each with a source map, minified and not):
//   web/dist/webeyetrack.js / .min.js        the library developers embed (web/src/index.js)
//   web/dist/tracker_worker.js / .min.js     Web Worker running the tracker (web/src/tracker_worker.js)
//   web/dist/landmark_worker.js / .min.js    Web Worker running the CPU landmark path (web/src/landmark_worker.js)
//   web/dist/jspsych.js / .min.js            the jsPsych extension and plugins as an ES module (`webeyetrack/jspsych`)
//   web/dist/demo.js / .min.js               the demo page's script (web/public/index.html)
//   web/dist/chunks/*                        lazily loaded code (the optional tasks-vision backend)
//   web/dist/webgazer.js / .min.js           the WebGazer drop-in, a classic script defining window.webgazer
//   web/dist/jspsych-webeyetrack.js / .min.js  the jsPsych 8 extension and plugins (classic script, globals)
//   web/dist/webeyetrack.d.ts                type declarations (web/src/index.d.ts + generated namespaces)
//   web/dist/face_geometry.json, landmarks/, models/blazegaze/, tfjs-backend-wasm/
//                                            the asset kit: with the workers, everything `assetBase` points at
//                                            (web/src/assets.js; web/README.md "Self-hosting")
// MediaPipe's wasm/model files are NOT bundled: they are fetched at run time from a configurable
// base URL (default /vendor/face_mesh/ and /vendor/tasks-vision/), served from node_modules.

import { cp, mkdir, readdir, readFile, rm, stat, writeFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import * as esbuild from 'esbuild';

const here = path.dirname(fileURLToPath(import.meta.url));
const src = path.join(here, 'src');
const dist = path.join(here, 'dist');
const repo = path.dirname(here);

/** Entry points: output name -> source file. */
export const ENTRIES = {
  webeyetrack: path.join(src, 'index.js'),
  tracker_worker: path.join(src, 'tracker_worker.js'),
  landmark_worker: path.join(src, 'landmark_worker.js'),
  jspsych: path.join(src, 'integrations', 'jspsych.js'),
  demo: path.join(src, 'demo', 'main.js'),
};

/**
 * esbuild options for one variant.
 * @param {boolean} minify
 * @returns {import('esbuild').BuildOptions}
 */
function options(minify) {
  return {
    entryPoints: ENTRIES,
    outdir: dist,
    bundle: true,
    format: 'esm',
    splitting: true,
    platform: 'browser',
    target: ['es2020'],
    sourcemap: true,
    minify,
    entryNames: minify ? '[name].min' : '[name]',
    chunkNames: minify ? 'chunks/[name]-[hash].min' : 'chunks/[name]-[hash]',
    legalComments: 'linked',
    logLevel: 'warning',
    metafile: true,
  };
}

/** TypeScript type of a constant's value. */
function tsType(value) {
  if (Array.isArray(value)) return `readonly ${typeof value[0]}[]`;
  return typeof value;
}

/**
 * web/src/index.d.ts (hand-written) plus the `constants` and `landmarkIds` namespaces, generated
 * from the modules themselves so that they cannot drift.
 */
async function declarations() {
  let text = await readFile(path.join(src, 'index.d.ts'), 'utf8');
  for (const [ns, file] of [['constants', 'constants.js'], ['landmarkIds', 'landmark_ids.js']]) {
    const mod = await import(pathToFileURL(path.join(src, file)).href);
    const lines = Object.entries(mod).map(([k, v]) => `  const ${k}: ${tsType(v)};`);
    text += `\n/** Generated from web/src/${file}. */\nexport declare namespace ${ns} {\n${lines.join('\n')}\n}\n`;
  }
  return text;
}

/**
 * The asset kit: destination under web/dist -> source (a file or a folder), with a filter.
 * face_geometry.json is the prebuilt copy tracked in web/assets/ (the package needs no Python);
 * the landmark models are fetched by `webeyetrack build-assets` (webeyetrack/landmark_models.py).
 */
export const KIT = [
  { to: 'face_geometry.json', from: path.join(here, 'assets', 'face_geometry.json') },
  { to: 'landmarks', from: path.join(repo, 'webeyetrack', 'assets', 'landmarks') },
  { to: 'tfjs-backend-wasm', from: path.join(repo, 'node_modules', '@tensorflow', 'tfjs-backend-wasm', 'dist'), filter: (f) => f.endsWith('.wasm') },
  // onnxruntime-web's wasm build (ort.wasm.min.mjs and the SIMD binary it loads): the CPU path's mesh
  ...['ort.wasm.min.mjs', 'ort-wasm-simd-threaded.mjs', 'ort-wasm-simd-threaded.wasm']
    .map((f) => ({ to: `onnxruntime-web/${f}`, from: path.join(repo, 'node_modules', 'onnxruntime-web', 'dist', f) })),
  // @mediapipe/face_mesh (the GPU landmark path), so that the kit served at /static/ is whole; 17 MB, so the
  // npm package leaves it out (package.json `files`): deployers copy it from the optional peer dependency.
  { to: 'face_mesh', from: path.join(repo, 'node_modules', '@mediapipe', 'face_mesh') },
  ...['model_card.json', 'encoder/model.json', 'encoder/group1-shard1of1.bin', 'head/model.json', 'head/group1-shard1of1.bin']
    .map((f) => ({ to: `models/blazegaze/${f}`, from: path.join(repo, 'models_tfjs', 'blazegaze', f) })),
];

/** Copy the asset kit into web/dist; returns the entries that are missing (a warning, not an error). */
export async function copyKit() {
  const missing = [];
  for (const { to, from, filter } of KIT) {
    const info = await stat(from).catch(() => null);
    if (!info) {
      missing.push(path.relative(repo, from));
      continue;
    }
    const dest = path.join(dist, to);
    await mkdir(path.dirname(dest), { recursive: true });
    await cp(from, dest, { recursive: true, filter: (f) => !filter || f === from || filter(f) });
  }
  return missing;
}

/**
 * Classic scripts (IIFE): the WebGazer drop-in (window.webgazer) and the jsPsych integration
 * (jsPsychExtensionWebEyeTrack and the plugins' globals).
 * @param {boolean} minify
 */
function classicOptions(minify) {
  const m = minify ? '.min' : '';
  return {
    entryPoints: {
      [`webgazer${m}`]: path.join(src, 'integrations', 'webgazer_global.js'),
      [`jspsych-webeyetrack${m}`]: path.join(src, 'integrations', 'jspsych_global.js'),
    },
    outdir: dist, bundle: true, format: 'iife', platform: 'browser', target: ['es2020'], sourcemap: true, minify,
    legalComments: 'linked', logLevel: 'warning', metafile: true,
  };
}

export async function build() {
  // Files are overwritten in place (never a moment without a bundle, should a server be serving
  // web/dist meanwhile); chunks left over from earlier builds are removed afterwards.
  await mkdir(dist, { recursive: true });
  const results = await Promise.all([options(false), options(true), classicOptions(false), classicOptions(true)].map((o) => esbuild.build(o)));
  await writeFile(path.join(dist, 'webeyetrack.d.ts'), await declarations());
  await cp(path.join(src, 'integrations', 'jspsych.d.ts'), path.join(dist, 'jspsych.d.ts'));
  for (const m of await copyKit()) console.warn(`asset kit: ${m} is missing (run \`webeyetrack build-assets\`)`);
  const outputs = results.flatMap((r) => Object.entries(r.metafile.outputs));
  const current = new Set(outputs.map(([file]) => path.resolve(file)));
  const chunkDir = path.join(dist, 'chunks');
  for (const name of await readdir(chunkDir).catch(() => [])) {
    const file = path.join(chunkDir, name);
    if (!current.has(file)) await rm(file, { force: true });
  }
  return outputs
    .filter(([file]) => file.endsWith('.js'))
    .map(([file, meta]) => ({ file: path.relative(process.cwd(), file), bytes: meta.bytes }));
}

if (process.argv[1] && path.resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  if (process.argv.includes('--watch')) {
    const ctx = await esbuild.context(options(false));
    await ctx.watch();
    console.log(`watching ${src} -> ${dist}`);
  } else {
    const files = await build();
    for (const { file, bytes } of files) console.log(`${file}  ${(bytes / 1024).toFixed(1)} KiB`);
  }
}
