// The recent GazeSamples the tracker keeps for validationReport(): bounded by age AND by count, so a
// long session at a high frame rate (or a clock that never advances) cannot grow it without limit.

export class SampleHistory {
  /**
   * @param {{maxAgeMs: number, maxCount: number}} limits  samples older than maxAgeMs (sample clock)
   *   before the newest are dropped; at most maxCount are kept
   */
  constructor({ maxAgeMs, maxCount }) {
    if (!(maxCount >= 1)) throw new RangeError(`maxCount must be >= 1, got ${maxCount}`);
    this.maxAgeMs = maxAgeMs;
    this.maxCount = Math.floor(maxCount);
    /** @type {import('./sample.js').GazeSample[]} */
    this.samples = [];
  }

  /** @param {import('./sample.js').GazeSample} s */
  push(s) {
    const a = this.samples;
    a.push(s);
    const cutoff = s.t - this.maxAgeMs;
    let drop = Math.max(0, a.length - this.maxCount);
    while (drop < a.length && a[drop].t < cutoff) drop++;
    if (drop) a.splice(0, drop);
  }

  /** Samples with fromMs <= t <= toMs. */
  between(fromMs, toMs) {
    return this.samples.filter((s) => s.t >= fromMs && s.t <= toMs);
  }

  get length() {
    return this.samples.length;
  }

  clear() {
    this.samples.length = 0;
  }
}
