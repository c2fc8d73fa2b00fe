// The page's handle on the tracker worker (tracker_worker.js): the Tracker's methods, one request
// each, on the one worker protocol (rpc.js). Request types are the Tracker's method names.

import { openModuleWorker } from '../assets.js';
import { createRpc } from '../rpc.js';

export class TrackerClient {
  /** @param {Worker} worker */
  constructor(worker) {
    this.worker = worker;
    this.rpc = createRpc(worker, { name: 'tracker' });
  }

  /** @param {string} url  the bundled tracker worker (any origin: see assets.js openModuleWorker) */
  static open(url) {
    return new TrackerClient(openModuleWorker(url, 'webeyetrack-tracker'));
  }

  /** @returns {Promise<{backend: string, model: {name: string, testFixture: boolean, embeddingDim: number} | null}>} */
  init(fields) {
    return this.rpc.call('init', fields);
  }

  /** @param {{fx: number, fy: number, cx: number, cy: number, width: number, height: number}} intrinsics */
  configure(intrinsics) {
    return this.rpc.call('configure', { intrinsics });
  }

  /**
   * One frame, after its landmarks; the bitmap (if any) is transferred and closed in the worker.
   * @param {import('./frame_loop.js').LoopFrame} frame
   * @param {{features?: boolean}} [options]
   * @returns {Promise<import('./result.js').TrackerResult>}
   */
  process(frame, { features = false } = {}) {
    const lm = frame.landmarks;
    const landmarksPx = lm.facePresent ? lm.landmarksPx : null;
    const fields = { t: frame.tMs, landmarksPx, numFaces: lm.numFaces, features, bitmap: frame.bitmap ?? null, pixels: frame.pixels ?? null };
    const transfer = [];
    if (frame.bitmap) transfer.push(frame.bitmap);
    if (frame.pixels) transfer.push(frame.pixels.data.buffer);
    if (landmarksPx && landmarksPx.byteLength === landmarksPx.buffer.byteLength) transfer.push(landmarksPx.buffer); // never a shared buffer
    frame.bitmap = null; // the worker owns it now
    return this.rpc.call('process', fields, transfer);
  }

  /** @returns {Promise<{samples: number, points: number, adapt: any}>} */
  addCalibrationPoint(target, fromMs, toMs, adapt = true) {
    return this.rpc.call('addCalibrationPoint', { target, fromMs, toMs, adapt });
  }

  addClick(target, t) {
    return this.rpc.call('addClick', { target, t });
  }

  personalise(t) {
    return this.rpc.call('personalise', { t });
  }

  resetCalibration() {
    return this.rpc.call('resetCalibration');
  }

  /** @returns {Promise<{weights: any, personalised: boolean, correction: any, card: {name: string}}>} */
  getHead() {
    return this.rpc.call('getHead');
  }

  setHead(weights, correction) {
    return this.rpc.call('setHead', { weights, correction });
  }

  memory() {
    return this.rpc.call('memory');
  }

  dispose() {
    return this.rpc.call('dispose');
  }

  /** Reject what is pending and end the worker. @param {Error} [reason] */
  close(reason) {
    this.rpc.close(reason);
  }
}
