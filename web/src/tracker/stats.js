// Small running statistics of the frame loop, bounded by count (never by time alone).

/** The last `capacity` values of a series, with percentiles. */
export class RollingWindow {
  /** @param {number} capacity  how many recent values are kept (>= 1) */
  constructor(capacity) {
    if (!(Number.isInteger(capacity) && capacity >= 1)) throw new RangeError(`capacity must be an integer >= 1, got ${capacity}`);
    this.capacity = capacity;
    this.values = new Float64Array(capacity);
    this.count = 0;
    this.next = 0;
  }

  /** @param {number} v */
  push(v) {
    this.values[this.next] = v;
    this.next = (this.next + 1) % this.capacity;
    if (this.count < this.capacity) this.count++;
  }

  /**
   * The p-th percentile (0-100) of the kept values, linear between order statistics (numpy's
   * default); null when empty.
   * @param {number} p
   */
  percentile(p) {
    if (!this.count) return null;
    const s = this.values.slice(0, this.count).sort();
    const pos = (Math.min(100, Math.max(0, p)) / 100) * (this.count - 1);
    const lo = Math.floor(pos), hi = Math.ceil(pos);
    return s[lo] + (s[hi] - s[lo]) * (pos - lo);
  }

  /** @returns {{p50: number | null, p95: number | null, count: number}} */
  summary() {
    return { p50: this.percentile(50), p95: this.percentile(95), count: this.count };
  }

  clear() {
    this.count = 0;
    this.next = 0;
  }
}

/** Events per second over the last full second. */
export class RateMeter {
  /** @param {() => number} [now]  ms clock */
  constructor(now = () => performance.now()) {
    this.now = now;
    this.since = null;
    this.count = 0;
    this.value = 0;
  }

  tick() {
    const t = this.now();
    if (this.since === null) this.since = t;
    this.count++;
    if (t - this.since >= 1000) {
      this.value = (1000 * this.count) / (t - this.since);
      this.since = t;
      this.count = 0;
    }
  }
}
