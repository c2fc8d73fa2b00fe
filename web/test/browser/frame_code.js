// Frame identity for clips played as Chromium's fake webcam. The fake capture device plays a Y4M
// in real time and loops it, and a page drops frames when it falls behind, so a page cannot tell
// from its own clock which frame of the clip it is looking at. Each frame therefore carries its
// index as a code stamped into the Y4M: `bits` blocks of `block` x `block` px along the bottom
// edge, right-aligned (far from a face), white (luma 235) for a 1 bit, black (16) for a 0, least
// significant bit leftmost, neutral chroma. Shared by benchmarks/realtime_session.mjs and
// web/test/browser/jspsych_groundtruth.test.js.

import { closeSync, openSync, readSync, writeSync } from 'node:fs';

/** The code's layout: 16 bits (65,536 frames) of 8 x 8 px blocks. */
export const FRAME_CODE = Object.freeze({ bits: 16, block: 8 });

/**
 * Copy the Y4M `src` to `dst` with each frame's index (0, 1, ...) stamped into its bottom-right
 * corner. Reads and writes one frame at a time (a session's Y4M is hundreds of MB).
 * @param {string} src  a 4:2:0 Y4M (what ffmpeg's yuv4mpegpipe writes for yuv420p)
 * @param {string} dst
 * @param {{bits: number, block: number}} [code=FRAME_CODE]
 * @returns {number} the number of frames
 */
export function stampFrameCodes(src, dst, { bits, block } = FRAME_CODE) {
  const fin = openSync(src, 'r');
  const fout = openSync(dst, 'w');
  try {
    const head = readLine(fin, 0, src);
    const header = head.line.toString('latin1');
    if (!header.startsWith('YUV4MPEG2 ')) throw new Error(`${src}: not a Y4M file (header ${JSON.stringify(header.slice(0, 40))})`);
    const tag = (c) => header.split(' ').find((t) => t.startsWith(c))?.slice(1);
    const w = Number(tag('W')), h = Number(tag('H'));
    const chroma = tag('C') ?? '420jpeg';
    if (!chroma.startsWith('420')) throw new Error(`${src}: chroma ${chroma}, only 4:2:0 is supported`);
    if (!(w > 0 && h > 0 && w % 2 === 0 && h % 2 === 0)) throw new Error(`${src}: bad frame size ${w} x ${h}`);
    if (bits * block > w || block > h || block % 2) throw new Error(`a ${bits}-bit code of ${block} px blocks does not fit a ${w} x ${h} frame`);
    writeSync(fout, head.line);
    const frameLen = (w * h * 3) / 2;
    const frame = Buffer.alloc(frameLen);
    const x0 = w - bits * block, y0 = h - block;
    let pos = head.next;
    let k = 0;
    for (;;) {
      const fh = readLine(fin, pos, src);
      if (fh === null) break;
      if (!fh.line.toString('latin1').startsWith('FRAME')) throw new Error(`${src}: frame ${k}: no FRAME header at byte ${pos}`);
      if (k >= 2 ** bits) throw new Error(`${src}: more than ${2 ** bits} frames for a ${bits}-bit code`);
      if (readSync(fin, frame, 0, frameLen, fh.next) !== frameLen) throw new Error(`${src}: frame ${k} is truncated`);
      for (let b = 0; b < bits; b++) {
        const v = (k >> b) & 1 ? 235 : 16;
        for (let y = y0; y < h; y++) frame.fill(v, y * w + x0 + b * block, y * w + x0 + (b + 1) * block);
      }
      const cw = w / 2, ch = h / 2;
      for (const base of [w * h, w * h + cw * ch]) {
        for (let y = y0 / 2; y < ch; y++) frame.fill(128, base + y * cw + x0 / 2, base + (y + 1) * cw);
      }
      writeSync(fout, fh.line);
      writeSync(fout, frame);
      pos = fh.next + frameLen;
      k += 1;
    }
    return k;
  } finally {
    closeSync(fin);
    closeSync(fout);
  }
}

/** The line (with its '\n') starting at byte `pos`, and where the next one starts; null at the end. */
function readLine(fd, pos, name) {
  const buf = Buffer.alloc(256);
  const n = readSync(fd, buf, 0, buf.length, pos);
  if (n === 0) return null;
  const end = buf.subarray(0, n).indexOf(0x0a);
  if (end < 0) throw new Error(`${name}: no line end within 256 bytes of byte ${pos}`);
  return { line: Buffer.from(buf.subarray(0, end + 1)), next: pos + end + 1 };
}

/**
 * Page-side source (for page.addScriptTag({content}) or page.addInitScript) defining
 * `window.__readCode(ctx, w, h, bits, block)`: the code of the frame drawn at full size (w x h)
 * into the 2D context `ctx` (at least its bottom-right corner). Each block is read over its inner
 * pixels (2 px in from each side, away from chroma bleeding and scaling), red channel > 128 = 1.
 * @returns {string}
 */
export function codeReaderSource() {
  return `
    window.__readCode = (ctx, w, h, bits, block) => {
      const d = ctx.getImageData(w - bits * block, h - block, bits * block, block).data;
      let k = 0;
      for (let b = 0; b < bits; b++) {
        let sum = 0;
        for (let yy = 2; yy < block - 2; yy++) for (let xx = 2; xx < block - 2; xx++) sum += d[4 * (yy * bits * block + b * block + xx)];
        if (sum / ((block - 4) * (block - 4)) > 128) k |= 1 << b;
      }
      return k;
    };`;
}

/**
 * Page-side source for page.addInitScript: the clip's own clock for the camera. Chromium's fake
 * camera stamps each frame with the time it delivered it, and on a busy machine it delivers a clip
 * unevenly (stalls of a few hundred ms, spans at 13 instead of 15 frames/s), so a page timed by
 * those stamps drifts against the clip. This wraps HTMLVideoElement.prototype
 * .requestVideoFrameCallback so that for a <video> showing a MediaStream the callback's
 * `metadata.mediaTime` is the frame's time in the clip, (pass * frames + code) / fps s, as a real
 * camera's timestamps are its capture times. The metadata also gets `clipFrame` (the code),
 * `clipPass` (0, 1, ... as the device loops the clip) and `deviceMediaTime` (the device's own
 * stamp). The code is read once per frame and video. `window.__clipClock.anomalies` lists frames
 * whose clip time did not increase (a misread code).
 * @param {{frames: number, fps: number, code?: {bits: number, block: number}}} clip
 * @returns {string}
 */
export function clipClockSource({ frames, fps, code = FRAME_CODE }) {
  if (!(frames > 0 && fps > 0)) throw new RangeError('clipClockSource: frames and fps must be positive');
  return `${codeReaderSource()}\n(${installClipClock.toString()})(${JSON.stringify({ frames, fps, bits: code.bits, block: code.block })});`;
}

/** Serialised into the page by clipClockSource (self-contained). */
function installClipClock({ frames, fps, bits, block }) {
  const proto = HTMLVideoElement.prototype;
  const original = proto.requestVideoFrameCallback;
  if (!original) return;
  const cw = bits * block;
  const state = new WeakMap(); // video -> {deviceMediaTime, k, pass, clipMs}
  const clock = { anomalies: [] };
  window.__clipClock = clock;
  let ctx = null;
  proto.requestVideoFrameCallback = function requestVideoFrameCallback(cb) {
    const video = this;
    return original.call(video, (now, md) => {
      if (!(video.srcObject instanceof MediaStream)) return cb(now, md);
      let s = state.get(video);
      if (!s || s.deviceMediaTime !== md.mediaTime) {
        ctx ??= new OffscreenCanvas(cw, block).getContext('2d', { willReadFrequently: true });
        ctx.drawImage(video, video.videoWidth - cw, video.videoHeight - block, cw, block, 0, 0, cw, block);
        const k = window.__readCode(ctx, cw, block, bits, block);
        const pass = s ? s.pass + (k < s.k - 5 ? 1 : 0) : 0;
        const clipMs = ((pass * frames + k) * 1000) / fps;
        if (s && clipMs <= s.clipMs) clock.anomalies.push({ k, after: s.k, pass });
        s = { deviceMediaTime: md.mediaTime, k, pass, clipMs };
        state.set(video, s);
      }
      return cb(now, { ...md, mediaTime: s.clipMs / 1000, clipFrame: s.k, clipPass: s.pass, deviceMediaTime: s.deviceMediaTime });
    });
  };
}
