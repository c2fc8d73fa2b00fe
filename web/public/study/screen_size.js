// Physical screen size from a card match (the "virtual chinrest" idea of Li, Joo, Yeatman & Reinecke,
// Sci. Rep. 2020): the participant holds any ID-1 card (bank card, driving licence; ISO/IEC 7810,
// 85.60 x 53.98 mm) against the screen and resizes an outline until it matches. That gives CSS px per
// cm, which browsers do not report (a CSS px is 1/96 in only nominally), and so the window's size in cm:
// the tracker needs it to place its answer on this screen, the quality report for accuracy in cm/deg.

export const CARD_WIDTH_CM = 8.56;
export const CARD_HEIGHT_CM = 5.398;
/** Nominal CSS px per cm (96 px per inch): the outline's starting size. */
export const NOMINAL_PX_PER_CM = 96 / 2.54;
/** Plausible CSS px per cm: a 32 in 1080p monitor is about 27, a phone at 3x about 60. */
export const PX_PER_CM_RANGE = [15, 120];

/** CSS px per cm from the matched outline width (px); throws on a non-positive or implausible width. */
export function pxPerCmFromCard(cardWidthPx) {
  const v = Number(cardWidthPx) / CARD_WIDTH_CM;
  if (!Number.isFinite(v) || v < PX_PER_CM_RANGE[0] || v > PX_PER_CM_RANGE[1]) {
    throw new RangeError(`a ${cardWidthPx} px card outline is not a plausible match (${v.toFixed(1)} px/cm)`);
  }
  return v;
}

/** {widthCm, heightCm} of a widthPx x heightPx (CSS px) area at pxPerCm. */
export function areaCm(widthPx, heightPx, pxPerCm) {
  if (!(widthPx > 0 && heightPx > 0 && pxPerCm > 0)) throw new RangeError('areaCm: sizes must be positive');
  return { widthCm: widthPx / pxPerCm, heightCm: heightPx / pxPerCm };
}
