// Face landmarks per frame in headless Chromium (--disable-gpu), each path alone on the machine:
// the CPU path (landmark_worker.js: MediaPipe's face mesh pipeline on TF.js wasm, in a worker) and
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
    // the CPU path: the landmark worker on the one RPC envelope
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
    const info = await call('init', { modelBase: '/assets/landmarks/', wasmBase: '/vendor/tfjs-backend-wasm/' });
    const cpu = { roundTrip: [], compute: [], mesh: [], detector: [], read: [], detections: 0, faces: 0 };
    for (let k = 0; k < n + 10; k++) {
      const bitmap = await grab();
      const t0 = performance.now();
      const r = await call('detect', { bitmap, t: k }, [bitmap]);
      const dt = performance.now() - t0;
      if (k < 10) continue; // warm-up
      cpu.roundTrip.push(dt);
      cpu.compute.push(r.result.timings.totalMs);
      cpu.mesh.push(r.result.timings.meshMs);
      cpu.read.push(r.result.timings.readMs);
      if (r.result.detected) { cpu.detections++; cpu.detector.push(r.result.timings.detectorMs); }
      if (r.result.facePresent) cpu.faces++;
    }
    w.terminate();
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
      info, glRenderer: glInfo,
      cpu: { roundTrip: summary(cpu.roundTrip), compute: summary(cpu.compute), mesh: summary(cpu.mesh), read: summary(cpu.read), detector: cpu.detector.length ? summary(cpu.detector) : null, detections: cpu.detections, faces: cpu.faces, frames: cpu.roundTrip.length },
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
console.log(`headless Chromium --disable-gpu; WebGL renderer: ${report.glRenderer}; TF.js ${report.info.backend}, SIMD ${report.info.simd}, threads ${report.info.threads}`);
console.log('landmarks per frame, ms (median / p90)');
console.log(`  CPU path, worker round trip        ${f(report.cpu.roundTrip)}   (${report.cpu.frames} frames, face on ${report.cpu.faces})`);
console.log(`  CPU path, compute in the worker    ${f(report.cpu.compute)}   (mesh ${f(report.cpu.mesh)}, pixel read ${f(report.cpu.read)})`);
console.log(`  CPU path, detector (ran ${report.cpu.detections}x)       ${report.cpu.detector ? f(report.cpu.detector) : '-'}`);
console.log(`  face_mesh (WebGL, main thread)     ${f(report.faceMesh.perFrame)}   (${report.faceMesh.frames} frames, face on ${report.faceMesh.faces})`);
console.log(`load average at the end: ${report.load.map((x) => x.toFixed(2)).join(' ')}; requests outside 127.0.0.1: ${report.blocked.length}`);
