// The speed probe of the live benchmarks: the same fixed piece of single-threaded JavaScript (a loop
// over a 32 KB array, L1-resident), timed; the median of `runs` runs in ms. A speed index of the
// machine at that moment: benchmarks/realtime_session.mjs reads it before each session,
// benchmarks/cpu_contention.mjs beside load on the other core.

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
