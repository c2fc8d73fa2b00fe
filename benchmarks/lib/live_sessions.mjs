// The live-session protocol shared by benchmarks/realtime_session.mjs (played as the webcam in
// Chromium) and benchmarks/track_sessions.mjs (the same sessions through `webeyetrack track`).
//
// SESSION (`webeyetrack synth session`, cached in build/bench/realtime/<name>/): 640x480, hfov
// 60 deg, a 34 x 19 cm screen of 1280 x 720 px with the camera 1 cm above it; phases:
// 0 calibration, 3x3 grid, 1500 ms a dot; 1 validation, 5 dots, head at rest; 2 free looking
// while the head glides to an offset (3-5 cm sideways, 5-8 cm nearer or farther, 6-10 deg
// turned) and stays there; 3 validation, the same 5 dots with the head moved. Faces whose
// variations no training set renders (the synthetic set uses v000-v119 of each photo).

import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import path from 'node:path';

import { FRAME_CODE as CODE, stampFrameCodes } from '../../web/test/browser/frame_code.js';
import { REPO_ROOT } from '../../web/test/browser/harness.js';
import { dotWindows, readSession, renderSession } from '../../web/test/browser/session_compare.js';

export const VIEW = { width: 1280, height: 720 };
export const SCREEN = { widthCm: 34, heightCm: 19, widthPx: VIEW.width, heightPx: VIEW.height, cameraOffsetCm: 1 };
export const DEFAULT_SUBJECTS = ['astronaut-v161', 'grace_hopper-v173', 'astronaut-v187', 'grace_hopper-v149'];
const OFFSETS = [
  { x_cm: 4, distance_cm: -7, yaw_deg: 8 },
  { x_cm: -5, y_cm: 1, distance_cm: 6, yaw_deg: -9 },
  { x_cm: 3, y_cm: -2, distance_cm: -5, yaw_deg: -6, pitch_deg: 5 },
  { x_cm: -3, distance_cm: 8, yaw_deg: 10 },
];
/** The same 5 validation dots before and after the head moves (none on the calibration grid). */
export const VALIDATION_TARGETS = [[0, 0], [-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]];

/**
 * The protocol's script for one face: 3x3 calibration, 5 dots with the head at rest, free looking
 * while the head glides to `offset`, the same 5 dots there. `free` is the free phase's head motion.
 */
export function protocolScript({ seed, subject, fps, offset, dotMs = 1500, freeMs = 12000,
  free = { drift_cm: 2, lean_cm: 6, yaw_deg: 10, pitch_deg: 6 } }) {
  const dots = (ph) => ({ dot_ms: dotMs, margin: 0.1, ...ph });
  return {
    seed, subject, fps, width: 640, height: 480, hfov_deg: 60,
    screen: { width_cm: SCREEN.widthCm, height_cm: SCREEN.heightCm, camera_offset_cm: SCREEN.cameraOffsetCm },
    phases: [
      dots({ type: 'calibration', grid: 3 }),
      dots({ type: 'validation', targets: VALIDATION_TARGETS }),
      { type: 'free', duration_ms: freeMs, fixation_ms: [250, 900], ...free, head_offset: offset },
      dots({ type: 'validation', targets: VALIDATION_TARGETS, head_offset: offset }),
    ],
  };
}

/** Session i's script: subject i mod subjects, head offset i mod 4, seed 301 + i. */
export function sessionScript(i, { fps = 30, freeMs = 12000, subjects = DEFAULT_SUBJECTS } = {}) {
  return protocolScript({ seed: 301 + i, subject: subjects[i % subjects.length], fps, freeMs, offset: OFFSETS[i % OFFSETS.length] });
}

/**
 * Render session i (cached), stamp each frame's index into a copy of the Y4M for the fake camera
 * (`opts.stamp`, default true), and find its dot windows: `calib` (9), `initial` (5, head still),
 * `final` (5, head moved).
 */
export function prepareSession(i, opts = {}) {
  const script = sessionScript(i, opts);
  const free = script.phases.find((ph) => ph.type === 'free');
  const name = `${i}-${script.subject}-${script.fps}fps-free${free.duration_ms}`;
  const dir = path.join(REPO_ROOT, 'build', 'bench', 'realtime', name);
  const want = JSON.stringify(script);
  if (existsSync(path.join(dir, 'script.json')) && readFileSync(path.join(dir, 'script.json'), 'utf8') !== want) {
    execFileSync('rm', ['-rf', dir]);
  }
  mkdirSync(dir, { recursive: true });
  console.log(`session ${name}: rendering (cached after the first run) ...`);
  renderSession(script, dir);
  writeFileSync(path.join(dir, 'script.json'), want);
  const coded = path.join(dir, 'coded.y4m');
  if (opts.stamp !== false && !existsSync(coded)) console.log(`  stamped ${stampFrameCodes(path.join(dir, 'session.y4m'), coded, CODE)} frames`);
  const s = readSession(dir);
  s.name = name;
  s.coded = coded;
  s.calib = dotWindows(s.truth, 'calibration');
  const val = dotWindows(s.truth, 'validation');
  const phases = [...new Set(val.map((w) => w.phaseIndex))].sort((a, b) => a - b);
  s.initial = val.filter((w) => w.phaseIndex === phases[0]);
  s.final = val.filter((w) => w.phaseIndex === phases[1]);
  if (s.calib.length !== 9 || s.initial.length !== 5 || s.final.length !== 5) throw new Error(`${name}: expected 9 + 5 + 5 dots`);
  return s;
}
