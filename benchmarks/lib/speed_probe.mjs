// The speed probe of the live benchmarks: the same fixed piece of single-threaded JavaScript (a loop
// over a 32 KB array, L1-resident), timed; the median of `runs` runs in ms. A speed index of the
// machine at that moment: benchmarks/realtime_session.mjs reads it before each session and samples
// it during the session (startSpeedProbeSampler), benchmarks/cpu_contention.mjs beside load on the
// other core.

/** @param {number} [runs] @returns {number} median ms */
export function speedProbeMs(runs = 7) {
  const a = new Float64Array(4096);
  const times = [];
  for (let r = 0; r < runs; r++) {
    const t0 = performance.now();
    let acc = 0;
    for (let k = 0; k < 1500; k++) for (let i = 0; i < a.length; i++) { a[i] = a[i] * 0.999 + Math.sqrt(i + k); acc += a[i]; }
    times.push(performance.now() - t0 + (acc === -1 ? 1 : 0)); // reading acc keeps the loop from being optimised away
  }
  return times.sort((x, y) => x - y)[Math.floor(runs / 2)];
}

/**
 * The probe sampled while something else runs: one probe run every `intervalMs` from this process's
 * event loop (about 20 ms of one core each time, so about 1 % at the default interval). The slow
 * regime of the shared VM can start under a running session, where a probe before it cannot see
 * it (docs/tracker/realtime.md); this one does. `stop()` ends the sampling and returns every
 * reading (`t` in ms since the start) and their median, p90 and max.
 * @param {number} [intervalMs]
 */
export function startSpeedProbeSampler(intervalMs = 2000) {
  const t0 = performance.now();
  const readings = [];
  const timer = setInterval(() => { readings.push({ t: Math.round(performance.now() - t0), ms: speedProbeMs(1) }); }, intervalMs);
  return {
    stop() {
      clearInterval(timer);
      const v = readings.map((r) => r.ms).sort((a, b) => a - b);
      const q = (p) => (v.length ? v[Math.min(v.length - 1, Math.floor(p * v.length))] : null);
      return { intervalMs, readings, median: q(0.5), p90: q(0.9), max: v.length ? v[v.length - 1] : null };
    },
  };
}
