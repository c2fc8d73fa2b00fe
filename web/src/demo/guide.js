// Face-positioning guide for the demo: is the face at a good distance, centred and well lit?
// Pure functions (no DOM) so that the thresholds are easy to read and to test.

/**
 * Thresholds of the positioning guide.
 * @typedef {Object} GuideOptions
 * @property {number} [minDistanceCm=35]  nearer than this: "move back"
 * @property {number} [maxDistanceCm=90]  farther than this: "move closer"
 * @property {number} [maxOffCentre=0.2]  face centre further than this from the image centre
 *   (fraction of the image width / height): "move left / right / up / down"
 * @property {number} [minLuma=50]  mean luminance (0-255, Rec. 601) of the face box below this: too dark
 * @property {number} [maxLuma=215]  above this: too bright
 */
export const GUIDE_DEFAULTS = Object.freeze({ minDistanceCm: 35, maxDistanceCm: 90, maxOffCentre: 0.2, minLuma: 50, maxLuma: 215 });

export { landmarkBox, meanLuma } from '../image_stats.js';

/**
 * @typedef {'no-face' | 'too-small' | 'too-near' | 'too-far' | 'too-dark' | 'too-bright' | 'off-centre' | 'good'} GuideCode
 * @typedef {{code: GuideCode, message: string}} GuideAdvice
 */

/**
 * What the participant should do, most important problem first: no face, light (landmarks and
 * distance are unreliable in bad light), distance, centring.
 * The camera image is shown mirrored, so "left" / "right" are the participant's own.
 * @param {{facePresent: boolean, measured: boolean, distanceCm: number | null, luma: number | null,
 *          centre: [number, number] | null}} m  centre: face box centre as a fraction of the image (u, v in [0, 1])
 * @param {GuideOptions} [options]
 * @returns {GuideAdvice}
 */
export function adviseFacePosition(m, options = {}) {
  const o = { ...GUIDE_DEFAULTS, ...options };
  if (!m.facePresent) return { code: 'no-face', message: 'No face found: face the camera in good light.' };
  if (!m.measured || m.distanceCm === null) return { code: 'too-small', message: 'Face too small to measure: move closer to the camera.' };
  const d = m.distanceCm.toFixed(0);
  if (m.luma !== null && m.luma < o.minLuma) return { code: 'too-dark', message: `Your face is badly lit (too dark, brightness ${m.luma.toFixed(0)}/255): turn on a light in front of you.` };
  if (m.luma !== null && m.luma > o.maxLuma) return { code: 'too-bright', message: `Your face is badly lit (too bright, brightness ${m.luma.toFixed(0)}/255): avoid direct light or a window behind the camera.` };
  if (m.distanceCm < o.minDistanceCm) return { code: 'too-near', message: `Face too near (${d} cm): move back to about 50–70 cm from the camera.` };
  if (m.distanceCm > o.maxDistanceCm) return { code: 'too-far', message: `Face too far (${d} cm): move closer, to about 50–70 cm from the camera.` };
  if (m.centre) {
    const [cu, cv] = m.centre;
    const dx = cu - 0.5, dy = cv - 0.5;
    if (Math.abs(dx) > o.maxOffCentre || Math.abs(dy) > o.maxOffCentre) {
      // Camera image (not mirrored): a face on the image's left is on the participant's right.
      const parts = [];
      if (dx < -o.maxOffCentre) parts.push('to your left');
      else if (dx > o.maxOffCentre) parts.push('to your right');
      if (dy < -o.maxOffCentre) parts.push('down');
      else if (dy > o.maxOffCentre) parts.push('up');
      return { code: 'off-centre', message: `Centre your face in the oval: move ${parts.join(' and ')} a little.` };
    }
  }
  return { code: 'good', message: `Good position (${d} cm from the camera).` };
}
