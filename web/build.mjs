// Build the browser bundles with esbuild (no CDN: every runtime asset is served by our server).
//
//   node web/build.mjs            # writes web/dist/
//   node web/build.mjs --watch    # rebuild on change
//
// Outputs (ES modules, each with a source map, minified and not):
//   web/dist/webeyetrack.js / .min.js        the library developers embed (web/src/index.js)
//   web/dist/geometry_worker.js / .min.js    Web Worker running the geometry core off the main thread
//   web/dist/demo.js / .min.js               the demo page's script (web/public/index.html)
//   web/dist/chunks/*                        lazily loaded code (the optional tasks-vision backend)
//   web/dist/webeyetrack.d.ts                type declarations (hand-written web/src/index.d.ts)
// MediaPipe's wasm/model files are NOT bundled: they are fetched at run time from a configurable
// base URL (default /vendor/face_mesh/ and /vendor/tasks-vision/), served from node_modules.

import { copyFile, mkdir, rm } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import * as esbuild from 'esbuild';

const here = path.dirname(fileURLToPath(import.meta.url));
const src = path.join(here, 'src');
const dist = path.join(here, 'dist');

/** Entry points: output name -> source file. */
export const ENTRIES = {
  webeyetrack: path.join(src, 'index.js'),
  geometry_worker: path.join(src, 'geometry_worker.js'),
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

export async function build() {
  await rm(dist, { recursive: true, force: true });
  await mkdir(dist, { recursive: true });
  const results = await Promise.all([esbuild.build(options(false)), esbuild.build(options(true))]);
  await copyFile(path.join(src, 'index.d.ts'), path.join(dist, 'webeyetrack.d.ts'));
  const outputs = results.flatMap((r) => Object.entries(r.metafile.outputs));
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
