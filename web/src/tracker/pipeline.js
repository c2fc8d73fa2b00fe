// The per-frame signal pipeline after the model: state, smoothing, fixations, GazeSample.
// Twin of webeyetrack/tracker/pipeline.py (parity-tested on tests/tracker/vectors/pipeline.json).
//
//   geometry status != 'ok'            -> 'noFace'
//   eyes closed                        -> 'blink'
//   no personalised head / no model    -> 'uncalibrated'
//   otherwise                          -> 'ok': the raw point of gaze is One-Euro smoothed
// Only 'ok' samples feed the smoother and the fixation detector; the smoother restarts after a gap
// longer than its `resetAfterMs`, the detector ends a fixation after `maxGapMs`.

import { EAR_CLOSED_THRESHOLD } from '../constants.js';
import { FixationDetector } from './fixation.js';
import { OneEuroFilter } from './one_euro.js';
import { gazeConfidence, headPoseFrom, makeGazeSample } from './sample.js';

/**
 * @typedef {Object} FrameSummary  what the pipeline needs from FrameFeatures
 * @property {'ok' | 'no_face' | 'too_small'} status
 * @property {'open' | 'closed' | null} eyeState
 * @property {[number, number] | null} ear
 * @property {number[][] | null} R  head -> camera, 3x3 rows
 * @property {[number, number, number] | null} faceOriginCm
 *
 * @typedef {Object} PipelineOptions
 * @property {import('./one_euro.js').OneEuroOptions | false} [smoothing]  false: no smoothing
 * @property {import('./fixation.js').FixationOptions} [fixation]
 * @property {number} [earThreshold=EAR_CLOSED_THRESHOLD]
 */

/** Summary of a FrameFeatures object (JS geometry core) for GazePipeline.step. */
export function summarize(f) {
  return {
    status: f.status,
    eyeState: f.eyeState ?? null,
    ear: f.ear ? [f.ear[0], f.ear[1]] : null,
    R: f.recon ? f.recon.R : null,
    faceOriginCm: f.recon ? [f.recon.faceOriginCm[0], f.recon.faceOriginCm[1], f.recon.faceOriginCm[2]] : null,
  };
}

export class GazePipeline {
  /** @param {import('../geometry/screen.js').Screen} screen @param {PipelineOptions} [options] */
  constructor(screen, options = {}) {
    this.screen = screen;
    this.filter = options.smoothing === false ? null : new OneEuroFilter(options.smoothing ?? {});
    this.fixations = new FixationDetector(options.fixation ?? {}, screen);
    this.earThreshold = options.earThreshold ?? EAR_CLOSED_THRESHOLD;
  }

  /**
   * One frame.
   * @param {number} tMs
   * @param {FrameSummary} frame
   * @param {[number, number] | null} rawPog  the model's normalised point of gaze (null without a personalised head)
   * @returns {{sample: import('./sample.js').GazeSample, events: import('./fixation.js').FixationEvent[]}}
   */
  step(tMs, frame, rawPog) {
    const measured = frame.status === 'ok' && frame.R && frame.faceOriginCm;
    const headPose = measured ? headPoseFrom(/** @type {number[][]} */ (frame.R), /** @type {number[]} */ (frame.faceOriginCm)) : null;
    const o = frame.faceOriginCm;
    const distance = measured && o ? Math.hypot(o[0], o[1], o[2]) : null;
    /** @type {import('./sample.js').GazeState} */
    let state;
    if (!measured) state = 'noFace';
    else if (frame.eyeState === 'closed') state = 'blink';
    else if (!rawPog) state = 'uncalibrated';
    else state = 'ok';
    let x = null, y = null;
    if (state === 'ok' && rawPog) {
      [x, y] = this.filter ? this.filter.filter(tMs, rawPog) : [rawPog[0], rawPog[1]];
    }
    const { fixationId, events } = this.fixations.push(tMs, x, y, distance);
    const sample = makeGazeSample({
      t: tMs, state, x, y, screen: this.screen, headPose, faceDistanceCm: distance, fixationId,
      confidence: state === 'ok' ? gazeConfidence(frame.ear, this.earThreshold, headPose) : 0,
    });
    return { sample, events };
  }

  /** Restart smoothing and fixation detection (e.g. after a pause). */
  reset() {
    this.filter?.reset();
    return this.fixations.flush();
  }
}
