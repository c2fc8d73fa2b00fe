// node --test tests/server/js/ : card-match screen measurement (web/public/study/screen_size.js).
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { CARD_WIDTH_CM, NOMINAL_PX_PER_CM, areaCm, pxPerCmFromCard } from '../../../web/public/study/screen_size.js';

test('a card matched at the nominal 96 px/inch gives the CSS reference size', () => {
  const pxPerCm = pxPerCmFromCard(CARD_WIDTH_CM * NOMINAL_PX_PER_CM);
  assert.ok(Math.abs(pxPerCm - 96 / 2.54) < 1e-9);
  const { widthCm, heightCm } = areaCm(1920, 1080, pxPerCm);
  assert.ok(Math.abs(widthCm - 1920 * 2.54 / 96) < 1e-9 && Math.abs(heightCm - 1080 * 2.54 / 96) < 1e-9);
});

test('a 24 in 1080p monitor (53.1 cm wide, 1920 px): the card spans 309 px', () => {
  const pxPerCm = pxPerCmFromCard(8.56 * 1920 / 53.1);
  assert.ok(Math.abs(areaCm(1920, 1080, pxPerCm).widthCm - 53.1) < 1e-9);
});

test('implausible matches are refused, not turned into a screen size', () => {
  for (const px of [0, -5, NaN, 50, 5000, 'abc']) assert.throws(() => pxPerCmFromCard(px), RangeError);
  assert.throws(() => areaCm(0, 100, 40), RangeError);
});
