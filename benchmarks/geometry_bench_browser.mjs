// Per-frame cost of the JavaScript geometry core (EAR + metric reconstruction + eye patch) on the
// golden MediaPipe landmarks, in Node and in headless Chromium (Debian's, via playwright-core).
//
//   node benchmarks/geometry_bench_browser.mjs [--iterations 200] [--no-browser] [--baseline REV]
//
// Prints one table: milliseconds per frame (median, mean, p95 over iterations x golden cases; calls
// faster than 1 ms are timed in batches) for each stage and for the whole
// FrameGeometry.process(landmarks, image). The eye patch is timed on the golden RGB images and on
// the same images as RGBA, which is what the live tracker warps (canvas ImageData).
// --baseline REV: the geometry core of git revision REV (its web/src, via `git archive`) is timed
// beside the working tree's, call by call in alternation, so that both see the same machine, and
// the table gains REV's median and the ratio REV / working tree (these shared machines drift: compare
// ratios from one run, not figures across runs).
// Chromium loads the source modules through Playwright routing on a local origin; every other
// request is blocked, nothing is fetched from the network.

import { execFileSync } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { mkdtempSync, rmSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { gunzipSync } from 'node:zlib';

const REPO = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const ORIGIN = 'http://127.0.0.1:9';

/**
 * The measured kernel. It runs unchanged in Node and in the page (serialised with toString), so it
 * may only use its arguments and globals common to both.
 * @param {Record<string, any>} geos  label -> the geometry module namespace (web/src/geometry/index.js)
 *   of one version; every stage is timed on each in turn, sample by sample
 * @param {Array<{name: string, intrinsics: any, landmarks: number[][], image: {data: Uint8Array, width: number, height: number}}>} cases
 * @param {{iterations: number, faceGeometry: any}} opts
 * @returns {Record<string, Record<string, {median: number, mean: number, p95: number, n: number}>>}  label -> stage -> times
 */
async function benchKernel(geos, cases, opts) {
  const rgba = (im) => {
    const px = im.width * im.height;
    const d = new Uint8ClampedArray(4 * px);
    for (let i = 0; i < px; i++) {
      d[4 * i] = im.data[3 * i];
      d[4 * i + 1] = im.data[3 * i + 1];
      d[4 * i + 2] = im.data[3 * i + 2];
      d[4 * i + 3] = 255;
    }
    return { data: d, width: im.width, height: im.height };
  };
  const versions = Object.entries(geos).map(([label, geo]) => {
    const fm = geo.FaceModel.fromJSON(opts.faceGeometry);
    const prepared = cases.map((c) => {
      const p = {
        lm: geo.asLandmarks(c.landmarks),
        intr: new geo.Intrinsics(c.intrinsics.fx, c.intrinsics.fy, c.intrinsics.cx, c.intrinsics.cy, c.intrinsics.width, c.intrinsics.height),
        image: c.image,
        imageRGBA: rgba(c.image),
      };
      p.recon = geo.reconstructFace(p.lm, p.intr, fm);
      p.H = geo.eyePatchHomography(p.recon, p.intr);
      p.frame = new geo.FrameGeometry(p.intr, fm);
      return p;
    });
    const out = new Uint8Array(128 * 512 * 3);
    const stages = {
      'EAR (both eyes)': (p) => geo.eyeAspectRatio(p.lm),
      'metric reconstruction': (p) => geo.reconstructFace(p.lm, p.intr, fm),
      'eye patch (homography + warp)': (p) => geo.warpEyePatch(p.image, geo.eyePatchHomography(p.recon, p.intr), out),
      'eye patch warp, RGBA (live)': (p) => geo.warpEyePatch(p.imageRGBA, p.H, out),
      'FrameGeometry.process (all)': (p) => p.frame.process(p.lm, p.image),
    };
    return { label, prepared, stages };
  });
  const results = {};
  for (const v of versions) results[v.label] = {};
  for (const name of Object.keys(versions[0].stages)) {
    // Warm-up (JIT), which also sizes the batch: fast stages are timed over several calls per
    // sample because browsers coarsen performance.now() (0.1 ms without cross-origin isolation).
    let batch = 1;
    for (const v of versions) {
      const fn = v.stages[name];
      const tw = performance.now();
      for (let w = 0; w < 20; w++) for (const p of v.prepared) fn(p);
      const estimate = (performance.now() - tw) / (20 * v.prepared.length);
      batch = Math.max(batch, Math.ceil(1.0 / Math.max(estimate, 1e-4)));
    }
    const times = versions.map(() => []);
    for (let it = 0; it < opts.iterations; it++) {
      for (let c = 0; c < cases.length; c++) {
        versions.forEach((v, k) => {
          const fn = v.stages[name], p = v.prepared[c];
          const t0 = performance.now();
          for (let b = 0; b < batch; b++) fn(p);
          times[k].push((performance.now() - t0) / batch);
        });
      }
    }
    versions.forEach((v, k) => {
      const t = times[k].sort((a, b) => a - b);
      results[v.label][name] = {
        median: t[Math.floor(t.length / 2)],
        mean: t.reduce((s, x) => s + x, 0) / t.length,
        p95: t[Math.floor(t.length * 0.95)],
        n: t.length * batch,
      };
    });
  }
  return results;
}

function parseArgs(argv) {
  const args = { iterations: 200, browser: true, baseline: null };
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === '--iterations') args.iterations = Number(argv[++i]);
    else if (argv[i] === '--no-browser') args.browser = false;
    else if (argv[i] === '--baseline') args.baseline = argv[++i];
    else throw new Error(`unknown argument ${argv[i]} (use --iterations N, --no-browser, --baseline REV)`);
  }
  if (!(args.iterations >= 1)) throw new Error('--iterations must be >= 1');
  if (args.baseline !== null && !args.baseline) throw new Error('--baseline needs a git revision');
  return args;
}

function loadInputs() {
  const golden = JSON.parse(readFileSync(path.join(REPO, 'tests/golden/geometry_vectors.json'), 'utf8'));
  const faceGeometry = JSON.parse(readFileSync(path.join(REPO, 'webeyetrack/assets/face_geometry.json'), 'utf8'));
  return { golden, faceGeometry };
}

/** REV's web/src in a temporary folder (removed by the caller); a clear error for an unknown REV. */
function checkoutBaseline(rev) {
  const dir = mkdtempSync(path.join(os.tmpdir(), 'webeyetrack-baseline-'));
  let tar;
  try {
    tar = execFileSync('git', ['-C', REPO, 'archive', '--format=tar', rev, 'web/src'], { stdio: ['ignore', 'pipe', 'pipe'] });
  } catch (err) {
    rmSync(dir, { recursive: true, force: true });
    throw new Error(`--baseline ${rev}: git archive failed: ${String(err.stderr || err.message).trim()}`, { cause: err });
  }
  execFileSync('tar', ['-x', '-C', dir], { input: tar });
  return dir;
}

/** @param {Record<string, string>} roots  label -> folder holding web/src */
async function runNode(golden, faceGeometry, iterations, roots) {
  const geos = {};
  for (const [label, root] of Object.entries(roots)) {
    geos[label] = await import(pathToFileURL(path.join(root, 'web/src/geometry/index.js')).href);
  }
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
  return benchKernel(geos, cases, { iterations, faceGeometry });
}

/** @param {Record<string, string>} roots  label -> folder holding web/src (the page sees each under /v<k>/web/src/) */
async function runChromium(golden, faceGeometry, iterations, roots) {
  const { chromium } = await import('playwright-core');
  const profile = mkdtempSync(path.join(os.tmpdir(), 'webeyetrack-bench-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM_PATH || '/usr/bin/chromium',
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const blocked = [];
  const labels = Object.keys(roots);
  try {
    await context.route('**/*', async (route) => {
      const url = new URL(route.request().url());
      if (url.origin !== ORIGIN) {
        blocked.push(url.href);
        return route.abort('blockedbyclient');
      }
      if (url.pathname === '/') return route.fulfill({ contentType: 'text/html', body: '<!doctype html><title>bench</title>' });
      const pathname = decodeURIComponent(url.pathname);
      let file = null;
      const m = /^\/v(\d+)(\/web\/src\/.*)$/.exec(pathname);
      if (m && labels[Number(m[1])] !== undefined) {
        const root = roots[labels[Number(m[1])]];
        const f = path.join(root, m[2]);
        if (f.startsWith(path.join(root, 'web', 'src'))) file = f;
      } else if (pathname.startsWith('/tests/golden/')) {
        const f = path.join(REPO, pathname);
        if (f.startsWith(path.join(REPO, 'tests', 'golden'))) file = f;
      }
      if (!file) return route.fulfill({ status: 404, body: 'not served' });
      const type = file.endsWith('.js') ? 'text/javascript' : 'application/octet-stream';
      return route.fulfill({ contentType: type, body: readFileSync(file) });
    });
    const page = await context.newPage();
    await page.goto(`${ORIGIN}/`);
    const meta = golden.cases.map((c) => ({ name: c.name, intrinsics: c.intrinsics, landmarks: c.landmarks_px, image: c.image }));
    const result = await page.evaluate(
      async ({ kernelSrc, meta, faceGeometry, iterations, labels }) => {
        const geos = {};
        for (let k = 0; k < labels.length; k++) geos[labels[k]] = await import(`/v${k}/web/src/geometry/index.js`);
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
        return { timings: await kernel(geos, cases, { iterations, faceGeometry }), ua: navigator.userAgent };
      },
      { kernelSrc: benchKernel.toString(), meta, faceGeometry, iterations, labels },
    );
    if (blocked.length) throw new Error(`the benchmark page requested outside resources: ${blocked.join(', ')}`);
    return result;
  } finally {
    await context.close();
    rmSync(profile, { recursive: true, force: true });
  }
}

function printTable(rows, baseline) {
  const header = ['runtime', 'stage', 'median ms', 'mean ms', 'p95 ms', 'samples'];
  if (baseline) header.push(`${baseline} median ms`, `${baseline} / this`);
  const body = rows.map((r) => {
    const cells = [r.runtime, r.stage, r.median.toFixed(4), r.mean.toFixed(4), r.p95.toFixed(4), String(r.n)];
    // a ratio needs two medians above the clock's resolution (Chromium coarsens performance.now())
    if (baseline) cells.push(r.base.median.toFixed(4), r.median > 0 && r.base.median > 0 ? (r.base.median / r.median).toFixed(2) : '-');
    return cells;
  });
  const widths = header.map((h, i) => Math.max(h.length, ...body.map((b) => b[i].length)));
  const line = (cells) => `| ${cells.map((c, i) => (i < 2 ? c.padEnd(widths[i]) : c.padStart(widths[i]))).join(' | ')} |`;
  console.log(line(header));
  console.log(`|${widths.map((w, i) => (i < 2 ? '-'.repeat(w + 2) : `${'-'.repeat(w + 1)}:`)).join('|')}|`);
  for (const b of body) console.log(line(b));
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const { golden, faceGeometry } = loadInputs();
  const roots = { this: REPO };
  const baseDir = args.baseline ? checkoutBaseline(args.baseline) : null;
  if (baseDir) roots[args.baseline] = baseDir;
  try {
    const rows = [];
    const add = (runtime, timings) => {
      for (const [stage, t] of Object.entries(timings.this)) {
        rows.push({ runtime, stage, ...t, base: baseDir ? timings[args.baseline][stage] : null });
      }
    };
    console.error(`golden cases: ${golden.cases.map((c) => `${c.name} (${c.image.width}x${c.image.height})`).join(', ')}`);
    add(`node ${process.version}`, await runNode(golden, faceGeometry, args.iterations, roots));
    if (args.browser) {
      const { timings, ua } = await runChromium(golden, faceGeometry, args.iterations, roots);
      const version = /Chrome\/([\d.]+)/.exec(ua)?.[1] ?? '?';
      add(`chromium ${version} headless`, timings);
    }
    printTable(rows, args.baseline);
  } finally {
    if (baseDir) rmSync(baseDir, { recursive: true, force: true });
  }
}

main().catch((err) => {
  console.error(err);
  process.exit(1);
});
