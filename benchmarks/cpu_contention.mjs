// How much one core's work slows the other core: the speed probe of benchmarks/realtime_session.mjs
// (a fixed loop over a 32 KB array, L1-resident, median of 9 runs) timed alone and then while a
// second process keeps the other core busy with one of three kinds of work:
//   l1      arithmetic on a 16 KB array (stays in the core's own cache)
//   stream  sequential passes over 8 MB (memory bandwidth, prefetch-friendly)
//   random  scattered reads and writes over 128 MB (cache and TLB misses)
// On a machine whose cores do not share anything but memory, the probe barely changes; on a
// virtual machine whose vCPUs share a physical core's caches or execution units (SMT siblings on the
// host) the probe slows down, and that is what the tracker's stages meet when the landmark worker
// and the tracker worker run at the same time (docs/tracker/realtime.md, "Two regimes").
//
//   node benchmarks/cpu_contention.mjs [--rounds 3] [--out build/bench/cpu_contention.json]
//
// Prints the probe's median per condition and its ratio to "alone" (interleaved rounds, so that a
// drift of the machine shows in every condition alike).

import { spawn } from 'node:child_process';
import { mkdirSync, writeFileSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { parseArgs } from 'node:util';
import { fileURLToPath } from 'node:url';

import { speedProbeMs } from './lib/speed_probe.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const { values: args } = parseArgs({
  options: {
    rounds: { type: 'string', default: '3' },
    out: { type: 'string', default: path.join(here, '..', 'build', 'bench', 'cpu_contention.json') },
    worker: { type: 'string' }, // internal: run as the neighbour process of this kind
  },
});

/** The neighbour's loop: runs until killed. */
function neighbour(kind) {
  if (kind === 'l1') {
    const a = new Float64Array(2048);
    for (let s = 0; ; s++) for (let i = 0; i < a.length; i++) a[i] = a[i] * 0.999 + Math.sqrt(i + s);
  }
  if (kind === 'stream') {
    const a = new Float64Array(1 << 20);
    for (;;) for (let i = 0; i < a.length; i++) a[i] = a[i] * 0.5 + i;
  }
  if (kind === 'random') {
    const n = 1 << 24;
    const a = new Float64Array(n);
    for (let s = 0; ; s++) for (let i = 0; i < n; i += 8) a[(i * 7919 + s) & (n - 1)] += 1;
  }
  throw new Error(`unknown neighbour ${kind}`);
}

if (args.worker) neighbour(args.worker);

const probeMs = () => speedProbeMs(9);

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function withNeighbour(kind) {
  if (kind === 'alone') return probeMs();
  const child = spawn(process.execPath, [fileURLToPath(import.meta.url), '--worker', kind], { stdio: 'ignore' });
  try {
    await sleep(700); // let it start and warm up
    return probeMs();
  } finally {
    child.kill('SIGKILL');
    await sleep(300);
  }
}

const kinds = ['alone', 'l1', 'stream', 'random'];
const rounds = Number(args.rounds);
if (!(rounds >= 1)) throw new Error('--rounds must be a positive number');
const ms = Object.fromEntries(kinds.map((k) => [k, []]));
console.log(`${os.cpus().length} CPUs (${os.cpus()[0]?.model}), load ${os.loadavg().map((x) => x.toFixed(2)).join(' ')}`);
for (let r = 0; r < rounds; r++) {
  for (const k of kinds) ms[k].push(await withNeighbour(k));
  console.log(`round ${r + 1}: ` + kinds.map((k) => `${k} ${ms[k][r].toFixed(1)} ms`).join(', '));
}
const median = (v) => [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];
const base = median(ms.alone);
console.log('\nspeed probe, median over rounds (ms), and its slowdown against "alone"');
for (const k of kinds) console.log(`  ${k.padEnd(7)} ${median(ms[k]).toFixed(1).padStart(6)}   x${(median(ms[k]) / base).toFixed(2)}`);
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify({ cpus: os.cpus().length, model: os.cpus()[0]?.model, load: os.loadavg(), ms,
  median: Object.fromEntries(kinds.map((k) => [k, median(ms[k])])), slowdown: Object.fromEntries(kinds.map((k) => [k, median(ms[k]) / base])) }, null, 1));
console.log(`report: ${path.relative(process.cwd(), args.out)}`);
