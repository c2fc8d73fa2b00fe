// Per-frame cost of the JavaScript geometry core (EAR + metric reconstruction + eye patch) on the
// golden MediaPipe landmarks, in Node and in headless Chromium (Debian's, via playwright-core).
//
//   node benchmarks/geometry_bench_browser.mjs [--iterations 200] [--no-browser]
//
// Prints one table: milliseconds per frame (median, mean, p95 over iterations x golden cases; calls
// faster than 1 ms are timed in batches) for
// each stage and for the whole FrameGeometry.process(landmarks, image). Chromium loads the source
// modules from the repository through Playwright routing on a local origin; every other request
// is blocked, nothing is fetched from the network.

import { readFileSync } from 'node:fs';
import { mkdtempSync, rmSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { gunzipSync } from 'node:zlib';

const REPO = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const ORIGIN = 'http://127.0.0.1:9';

/**
 * The measured kernel. It runs unchanged in Node and in the page (serialised with toString), so it
 * may only use its arguments and globals common to both.
 * @param {any} geo  the geometry module namespace (web/src/geometry/index.js)
 * @param {Array<{name: string, intrinsics: any, landmarks: number[][], image: {data: Uint8Array, width: number, height: number}}>} cases
 * @param {{iterations: number, faceGeometry: any}} opts
 */
async function benchKernel(geo, cases, opts) {
  const fm = geo.FaceModel.fromJSON(opts.faceGeometry);
  const prepared = cases.map((c) => ({
    lm: geo.asLandmarks(c.landmarks),
    intr: new geo.Intrinsics(c.intrinsics.fx, c.intrinsics.fy, c.intrinsics.cx, c.intrinsics.cy, c.intrinsics.width, c.intrinsics.height),
    image: c.image,
  }));
  const out = new Uint8Array(128 * 512 * 3);
  const stages = {
    'EAR (both eyes)': (p) => geo.eyeAspectRatio(p.lm),
    'metric reconstruction': (p) => geo.reconstructFace(p.lm, p.intr, fm),
    'eye patch (homography + warp)': (p) => geo.warpEyePatch(p.image, geo.eyePatchHomography(p.recon, p.intr), out),
    'FrameGeometry.process (all)': (p) => p.frame.process(p.lm, p.image),
  };
  for (const p of prepared) {
    p.recon = geo.reconstructFace(p.lm, p.intr, fm);
    p.frame = new geo.FrameGeometry(p.intr, fm);
  }
  const results = {};
  for (const [name, fn] of Object.entries(stages)) {
    // Warm-up (JIT), which also sizes the batch: fast stages are timed over several calls per
    // sample because browsers coarsen performance.now() (0.1 ms without cross-origin isolation).
    const tw = performance.now();
    for (let w = 0; w < 20; w++) for (const p of prepared) fn(p);
    const estimate = (performance.now() - tw) / (20 * prepared.length);
    const batch = Math.max(1, Math.ceil(1.0 / Math.max(estimate, 1e-4)));
    const times = [];
    for (let it = 0; it < opts.iterations; it++) {
      for (const p of prepared) {
        const t0 = performance.now();
        for (let b = 0; b < batch; b++) fn(p);
        times.push((performance.now() - t0) / batch);
      }
    }
    times.sort((a, b) => a - b);
    results[name] = {
      median: times[Math.floor(times.length / 2)],
      mean: times.reduce((s, t) => s + t, 0) / times.length,
      p95: times[Math.floor(times.length * 0.95)],
      n: times.length * batch,
    };
  }
  return results;
}

function parseArgs(argv) {
  const args = { iterations: 200, browser: true };
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === '--iterations') args.iterations = Number(argv[++i]);
    else if (argv[i] === '--no-browser') args.browser = false;
    else throw new Error(`unknown argument ${argv[i]} (use --iterations N, --no-browser)`);
  }
  if (!(args.iterations >= 1)) throw new Error('--iterations must be >= 1');
  return args;
}

function loadInputs() {
  const golden = JSON.parse(readFileSync(path.join(REPO, 'tests/golden/geometry_vectors.json'), 'utf8'));
  const faceGeometry = JSON.parse(readFileSync(path.join(REPO, 'webeyetrack/assets/face_geometry.json'), 'utf8'));
  return { golden, faceGeometry };
}

async function runNode(golden, faceGeometry, iterations) {
  const geo = await import(path.join(REPO, 'web/src/geometry/index.js'));
  const cases = golden.cases.map((c) => ({
    name: c.name,
    intrinsics: c.intrinsics,
    landmarks: c.landmarks_px,
    image: {
      data: new Uint8Array(gunzipSync(readFileSync(path.join(REPO, 'tests/golden', c.image.file)))),
      width: c.image.width,
      height: c.image.height,
    },
  }));
  return benchKernel(geo, cases, { iterations, faceGeometry });
}

async function runChromium(golden, faceGeometry, iterations) {
  const { chromium } = await import('playwright-core');
  const profile = mkdtempSync(path.join(os.tmpdir(), 'webeyetrack-bench-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM_PATH || '/usr/bin/chromium',
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const blocked = [];
  try {
    await context.route('**/*', async (route) => {
      const url = new URL(route.request().url());
      if (url.origin !== ORIGIN) {
        blocked.push(url.href);
        return route.abort('blockedbyclient');
      }
      if (url.pathname === '/') return route.fulfill({ contentType: 'text/html', body: '<!doctype html><title>bench</title>' });
      const file = path.join(REPO, decodeURIComponent(url.pathname));
      if (!file.startsWith(path.join(REPO, 'web', 'src')) && !file.startsWith(path.join(REPO, 'tests', 'golden'))) {
        return route.fulfill({ status: 404, body: 'not served' });
      }
      const type = file.endsWith('.js') ? 'text/javascript' : 'application/octet-stream';
      return route.fulfill({ contentType: type, body: readFileSync(file) });
    });
    const page = await context.newPage();
    await page.goto(`${ORIGIN}/`);
    const meta = golden.cases.map((c) => ({ name: c.name, intrinsics: c.intrinsics, landmarks: c.landmarks_px, image: c.image }));
    const result = await page.evaluate(
      async ({ kernelSrc, meta, faceGeometry, iterations }) => {
        const geo = await import('/web/src/geometry/index.js');
        const gunzip = async (url) => {
          const res = await fetch(url);
          const stream = res.body.pipeThrough(new DecompressionStream('gzip'));
          return new Uint8Array(await new Response(stream).arrayBuffer());
        };
        const cases = [];
        for (const c of meta) {
          const data = await gunzip(`/tests/golden/${c.image.file}`);
          cases.push({ ...c, image: { data, width: c.image.width, height: c.image.height } });
        }
        const kernel = new Function(`return (${kernelSrc})`)();
        return { timings: await kernel(geo, cases, { iterations, faceGeometry }), ua: navigator.userAgent };
      },
      { kernelSrc: benchKernel.toString(), meta, faceGeometry, iterations },
    );
    if (blocked.length) throw new Error(`the benchmark page requested outside resources: ${blocked.join(', ')}`);
    return result;
  } finally {
    await context.close();
    rmSync(profile, { recursive: true, force: true });
  }
}

function printTable(rows) {
  const header = ['runtime', 'stage', 'median ms', 'mean ms', 'p95 ms', 'samples'];
  const body = rows.map((r) => [r.runtime, r.stage, r.median.toFixed(4), r.mean.toFixed(4), r.p95.toFixed(4), String(r.n)]);
  const widths = header.map((h, i) => Math.max(h.length, ...body.map((b) => b[i].length)));
  const line = (cells) => `| ${cells.map((c, i) => (i < 2 ? c.padEnd(widths[i]) : c.padStart(widths[i]))).join(' | ')} |`;
  console.log(line(header));
  console.log(`|${widths.map((w, i) => (i < 2 ? '-'.repeat(w + 2) : `${'-'.repeat(w + 1)}:`)).join('|')}|`);
  for (const b of body) console.log(line(b));
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const { golden, faceGeometry } = loadInputs();
  const rows = [];
  const add = (runtime, timings) => {
    for (const [stage, t] of Object.entries(timings)) rows.push({ runtime, stage, ...t });
  };
  console.error(`golden cases: ${golden.cases.map((c) => `${c.name} (${c.image.width}x${c.image.height})`).join(', ')}`);
  add(`node ${process.version}`, await runNode(golden, faceGeometry, args.iterations));
  if (args.browser) {
    const { timings, ua } = await runChromium(golden, faceGeometry, args.iterations);
    const version = /Chrome\/([\d.]+)/.exec(ua)?.[1] ?? '?';
    add(`chromium ${version} headless`, timings);
  }
  printTable(rows);
}

main().catch((err) => {
  console.error(err);
  process.exit(1);
});
