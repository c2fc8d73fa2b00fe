// The built-in dot sequence behind WebEyeTrack.calibrate() and validate(): show each dot, wait for
// the tracker to process frames, and return for each dot the window after the eyes settled on it
// (on the GazeSample clock).

import { DotOverlay } from './dot_ui.js';

/**
 * Resolves with the first sample at or after GazeSample time `tMs`.
 * @param {{lastSample: import('./sample.js').GazeSample | null, onGaze: (cb: (s: any) => void) => () => void}} tracker
 * @param {number} tMs
 * @param {number} [timeoutMs=10000]
 * @returns {Promise<import('./sample.js').GazeSample>}
 */
export function sampleAtOrAfter(tracker, tMs, timeoutMs = 10000) {
  return new Promise((resolve, reject) => {
    if (tracker.lastSample && tracker.lastSample.t >= tMs) return resolve(tracker.lastSample);
    const timer = setTimeout(() => {
      off();
      reject(new Error('no frames processed (is the tracker started and a face visible?)'));
    }, timeoutMs);
    const off = tracker.onGaze((s) => {
      if (s.t >= tMs) {
        clearTimeout(timer);
        off();
        resolve(s);
      }
    });
  });
}

/**
 * Show the dots one after the other.
 * @param {{lastSample: any, onGaze: any}} tracker
 * @param {[number, number][]} targets  normalised
 * @param {{dotMs: number, settleMs: number, container?: HTMLElement}} timing
 * @returns {Promise<{target: [number, number], fromMs: number, toMs: number}[]>}
 */
export async function runDots(tracker, targets, { dotMs, settleMs, container }) {
  const ui = new DotOverlay(container);
  const windows = [];
  try {
    for (const target of targets) {
      ui.show(target);
      const shownAt = (await sampleAtOrAfter(tracker, tracker.lastSample ? tracker.lastSample.t : 0)).t;
      await new Promise((r) => setTimeout(r, dotMs));
      const end = await sampleAtOrAfter(tracker, shownAt + dotMs);
      windows.push({ target, fromMs: shownAt + settleMs, toMs: end.t });
    }
  } finally {
    ui.remove();
  }
  return windows;
}
