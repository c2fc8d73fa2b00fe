// Face landmarks per frame in headless Chromium (--disable-gpu), each path alone on the machine:
// the CPU path (landmark_worker.js: MediaPipe's face mesh pipeline on wasm, in a worker; its mesh on
// onnxruntime-web and on TF.js, in alternating rounds) and
// the legacy @mediapipe/face_mesh build (WebGL, here on SwiftShader, main thread), on the same
// frames of the fake-webcam clip. Prints median / p90 ms per frame: for the CPU path the whole
// worker round trip (transfer, pixel read, crop, mesh, post-processing) and the compute inside the
// worker (detector when it ran, mesh), plus how often the detector ran.
//
//   node benchmarks/landmarks_bench_browser.mjs [--frames 150] [--out build/bench/landmarks_bench.json]

import { mkdirSync, rmSync, writeFileSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { parseArgs } from 'node:util';

import { build } from '../web/build.mjs';
import { REPO_ROOT, launchBrowser, makeFakeWebcam, startServer, tempDir } from '../web/test/browser/harness.js';

const { values: args } = parseArgs({
  options: {
    frames: { type: 'string', default: '150' },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'landmarks_bench.json') },
  },
});
const frames = Number(args.frames);
if (!(frames >= 10)) throw new Error('--frames must be >= 10');

await build();
const tmp = tempDir('webeyetrack-lmbench-');
const clip = makeFakeWebcam(path.join(tmp, 'astronaut.y4m'), ['--frames', '60', '--fps', '30']);
const server = await startServer();
const browser = await launchBrowser({ fakeVideo: clip });
let report;
try {
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/api/health`);
  report = await page.evaluate(async (n) => {
    const { createFaceLandmarker } = await import('/static/webeyetrack.js');
    const stream = await navigator.mediaDevices.getUserMedia({ video: { width: 640, height: 480 } });
    const v = document.createElement('video');
    v.muted = true;
    v.srcObject = stream;
    await v.play();
    const grab = async () => createImageBitmap(v);
    const q = (a, p) => { const s = [...a].sort((x, y) => x - y); return s[Math.min(s.length - 1, Math.floor(p * s.length))]; };
    const summary = (a) => ({ median: q(a, 0.5), p90: q(a, 0.9), n: a.length });
    // the CPU path: the landmark worker on the one RPC envelope, with the mesh on onnxruntime-web
    // and on TF.js, in alternating rounds (two workers each), so both meet the same machine
    const runCpu = async (meshRuntime, frames, acc) => {
      const w = new Worker('/static/landmark_worker.js', { type: 'module' });
      let id = 0;
      const call = (type, fields, transfer = []) => new Promise((resolve, reject) => {
        const my = ++id;
        const on = (ev) => {
          if (ev.data?.rpc !== 1 || ev.data.id !== my) return;
          w.removeEventListener('message', on);
          if (ev.data.ok) resolve(ev.data.result); else reject(new Error(ev.data.error.message));
        };
        w.addEventListener('message', on);
        w.postMessage({ rpc: 1, id: my, type, fields }, transfer);
      });
      const t0 = performance.now();
      acc.info = await call('init', { modelBase: '/assets/landmarks/', wasmBase: '/vendor/tfjs-backend-wasm/', ortBase: '/vendor/onnxruntime-web/', meshRuntime });
      acc.startMs.push(performance.now() - t0);
      for (let k = 0; k < frames + 10; k++) {
        const bitmap = await grab();
        const t1 = performance.now();
        const r = await call('detect', { bitmap, t: k }, [bitmap]);
        const dt = performance.now() - t1;
        if (k < 10) continue; // warm-up
        acc.roundTrip.push(dt);
        acc.compute.push(r.result.timings.totalMs);
        acc.mesh.push(r.result.timings.meshMs);
        acc.read.push(r.result.timings.readMs);
        if (r.result.detected) { acc.detections++; acc.detector.push(r.result.timings.detectorMs); }
        if (r.result.facePresent) acc.faces++;
      }
      w.terminate();
    };
    const RUNTIMES = ['onnx', 'tfjs'];
    const acc = Object.fromEntries(RUNTIMES.map((rt) => [rt, { roundTrip: [], compute: [], mesh: [], detector: [], read: [], detections: 0, faces: 0, startMs: [], info: null }]));
    for (let round = 0; round < 2; round++) for (const rt of RUNTIMES) await runCpu(rt, Math.ceil(n / 2), acc[rt]);
    const cpuSummary = (c) => ({
      info: c.info, startMs: c.startMs, roundTrip: summary(c.roundTrip), compute: summary(c.compute), mesh: summary(c.mesh), read: summary(c.read),
      detector: c.detector.length ? summary(c.detector) : null, detections: c.detections, faces: c.faces, frames: c.roundTrip.length,
    });
    // the WebGL path on the main thread
    const fm = await createFaceLandmarker();
    const gl = { perFrame: [], faces: 0 };
    for (let k = 0; k < Math.min(n, 40) + 3; k++) {
      const bitmap = await grab();
      const t0 = performance.now();
      const r = await fm.detect(bitmap);
      const dt = performance.now() - t0;
      bitmap.close();
      if (k < 3) continue;
      gl.perFrame.push(dt);
      if (r.facePresent) gl.faces++;
    }
    fm.close();
    stream.getTracks().forEach((t) => t.stop());
    const glInfo = (() => {
      const c = document.createElement('canvas').getContext('webgl');
      const ext = c?.getExtension('WEBGL_debug_renderer_info');
      return c ? c.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : c.RENDERER) : null;
    })();
    return {
      glRenderer: glInfo,
      cpu: Object.fromEntries(RUNTIMES.map((rt) => [rt, cpuSummary(acc[rt])])),
      faceMesh: { perFrame: summary(gl.perFrame), faces: gl.faces, frames: gl.perFrame.length },
    };
  }, frames);
} finally {
  await browser.close();
  await server.stop();
  rmSync(tmp, { recursive: true, force: true });
}
report.blocked = browser.blocked;
report.load = os.loadavg();
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify(report, null, 2));
const f = (s) => `${s.median.toFixed(1)} / ${s.p90.toFixed(1)}`;
const info = report.cpu.onnx.info;
console.log(`headless Chromium --disable-gpu; WebGL renderer: ${report.glRenderer}; TF.js ${info.backend}, SIMD ${info.simd}, threads ${info.threads}`);
console.log('landmarks per frame, ms (median / p90)');
for (const [rt, c] of Object.entries(report.cpu)) {
  const label = `CPU path, mesh on ${c.info.meshRuntime} (asked ${rt})`;
  console.log(`  ${label.padEnd(36)} round trip ${f(c.roundTrip)}, compute ${f(c.compute)}, mesh ${f(c.mesh)}, pixel read ${f(c.read)}   (${c.frames} frames, face on ${c.faces}, detector ${c.detections}x, start ${c.startMs.map((x) => x.toFixed(0)).join(' / ')} ms)`);
}
const ratio = report.cpu.onnx.mesh.median / report.cpu.tfjs.mesh.median;
console.log(`  mesh median onnx / tfjs: ${ratio.toFixed(2)}`);
console.log(`  face_mesh (WebGL, main thread)     ${f(report.faceMesh.perFrame)}   (${report.faceMesh.frames} frames, face on ${report.faceMesh.faces})`);
console.log(`load average at the end: ${report.load.map((x) => x.toFixed(2)).join(' ')}; requests outside 127.0.0.1: ${report.blocked.length}`);
