// The one validation metric (accuracy = mean per-sample offset; precision RMS-S2S and SD; cm, deg,
// px; data loss), pinned by tests/golden/metrics_vectors.json, which the Python tracker and the
// study server's report are held to as well (tests/tracker/test_metrics_golden.py).
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import test from 'node:test';

import { validationMetrics } from '../../src/tracker/metrics.js';

const { cases } = JSON.parse(readFileSync(new URL('../../../tests/golden/metrics_vectors.json', import.meta.url), 'utf8'));
const KEYS = [['accuracy', 'accuracy'], ['precision', 'precision'], ['precisionSd', 'precision_sd']];

function near(a, b, what) {
  if (b === null) return assert.equal(a, null, what);
  assert.ok(Math.abs(a - b) <= 1e-9 * Math.abs(b) + 1e-12, `${what}: ${a} vs ${b}`);
}

for (const c of cases) {
  test(`validationMetrics matches the golden vectors: ${c.name}`, () => {
    const points = c.points.map((p) => ({
      target: p.target,
      samples: p.samples.map((s) => ({ state: s.state, x: s.x, y: s.y, faceDistanceCm: s.distance_cm })),
    }));
    const sc = c.screen;
    const r = validationMetrics(points, { widthCm: sc.width_cm, heightCm: sc.height_cm, widthPx: sc.width_px, heightPx: sc.height_px },
      { defaultDistanceCm: c.default_distance_cm });
    c.expected.points.forEach((want, i) => {
      const got = r.points[i];
      assert.deepEqual([got.samples, got.valid], [want.samples, want.valid], `point ${i} counts`);
      near(got.dataLossPct, want.data_loss_pct, `point ${i} data loss`);
      for (const [js, py] of KEYS) for (const u of ['cm', 'deg', 'px']) near(got[js][u], want[py][u], `point ${i} ${js}.${u}`);
    });
    for (const [js, py] of KEYS) for (const u of ['cm', 'deg', 'px']) near(r.overall[js][u], c.expected.overall[py][u], `overall ${js}.${u}`);
    near(r.overall.dataLossPct, c.expected.overall.data_loss_pct, 'overall data loss');
  });
}

test('the hand case reads as the definition says', () => {
  const hand = cases.find((c) => c.name === 'hand');
  // two samples 4 cm right of the centre target, eye at 50 cm: atan(4/50)
  near(hand.expected.points[0].accuracy.deg, (Math.atan2(4, 50) * 180) / Math.PI, 'centre target');
});
