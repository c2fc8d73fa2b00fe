// A close-up of the fake-webcam clip for the tests whose face-position guide must say "good":
// the astronaut clip (scripts/make_fake_webcam.py) shows the face small and high in the frame
// (guide: "move down", "too far"); zoomY4m crops a window around the face and scales it back up to
// the frame size (nearest neighbour, every plane of the I420 frames), so the face is centred and at
// about 50 cm; `still` repeats the first frame (eyes and head that never move: a known, constant gaze).

import { readFileSync, writeFileSync } from 'node:fs';

/**
 * @param {string} src  a .y4m clip (I420, "C420jpeg" or similar, progressive)
 * @param {string} dst
 * @param {{cx: number, cy: number, zoom: number, still?: boolean}} view  window centre as a fraction of the
 *   frame, zoom factor (> 1); still: every frame is the first one (a face that does not move at all)
 * @returns {string} dst
 */
export function zoomY4m(src, dst, { cx, cy, zoom, still = false }) {
  const buf = readFileSync(src);
  const headerEnd = buf.indexOf(0x0a);
  const header = buf.subarray(0, headerEnd).toString('ascii');
  const w = Number(/ W(\d+)/.exec(header)[1]), h = Number(/ H(\d+)/.exec(header)[1]);
  const planes = [[w, h], [w / 2, h / 2], [w / 2, h / 2]];
  const frameBytes = (w * h * 3) / 2;
  const out = [buf.subarray(0, headerEnd + 1)];
  let pos = headerEnd + 1;
  let first = null;
  while (pos < buf.length) {
    const lineEnd = buf.indexOf(0x0a, pos);
    out.push(buf.subarray(pos, lineEnd + 1)); // "FRAME\n"
    pos = lineEnd + 1;
    const frame = buf.subarray(pos, pos + frameBytes);
    if (still && first) {
      out.push(first);
      pos += frameBytes;
      continue;
    }
    const res = Buffer.alloc(frameBytes);
    let off = 0;
    for (const [pw, ph] of planes) {
      const x0 = cx * pw - pw / zoom / 2, y0 = cy * ph - ph / zoom / 2;
      for (let y = 0; y < ph; y++) {
        const sy = Math.min(ph - 1, Math.max(0, Math.floor(y0 + y / zoom)));
        for (let x = 0; x < pw; x++) {
          const sx = Math.min(pw - 1, Math.max(0, Math.floor(x0 + x / zoom)));
          res[off + y * pw + x] = frame[off + sy * pw + sx];
        }
      }
      off += pw * ph;
    }
    out.push(res);
    first ??= res;
    pos += frameBytes;
  }
  writeFileSync(dst, Buffer.concat(out));
  return dst;
}
