// Pinhole camera intrinsics (OpenCV convention: x right, y down, z forward; pixels; cm).
// Twin of webeyetrack/geometry/camera.py.

import { DEFAULT_HFOV_DEG } from '../constants.js';

/** Focal lengths and principal point in pixels, for an image of `width` x `height`. */
export class Intrinsics {
  /**
   * @param {number} fx  focal length along x, px
   * @param {number} fy  focal length along y, px
   * @param {number} cx  principal point x, px (pixel centres at integer coordinates)
   * @param {number} cy  principal point y, px
   * @param {number} width  image width, px
   * @param {number} height  image height, px
   */
  constructor(fx, fy, cx, cy, width, height) {
    this.fx = fx;
    this.fy = fy;
    this.cx = cx;
    this.cy = cy;
    this.width = width;
    this.height = height;
    Object.freeze(this);
  }

  /**
   * Real intrinsics: a known focal length (square pixels); principal point default = centre.
   * @param {number} width
   * @param {number} height
   * @param {number} focalPx
   * @param {number | null} [cx]
   * @param {number | null} [cy]
   * @returns {Intrinsics}
   */
  static fromFocal(width, height, focalPx, cx = null, cy = null) {
    if (!(focalPx > 0)) throw new RangeError('focal length must be positive');
    return new Intrinsics(
      Number(focalPx),
      Number(focalPx),
      cx === null || cx === undefined ? (width - 1) / 2.0 : Number(cx),
      cy === null || cy === undefined ? (height - 1) / 2.0 : Number(cy),
      Math.trunc(width),
      Math.trunc(height),
    );
  }

  /**
   * Assumed intrinsics: focal length from a horizontal field of view, principal point at the
   * image centre ((W-1)/2, (H-1)/2). f = W / (2 tan(hfov/2)).
   * @param {number} width
   * @param {number} height
   * @param {number} [hfovDeg=DEFAULT_HFOV_DEG]
   * @returns {Intrinsics}
   */
  static fromFov(width, height, hfovDeg = DEFAULT_HFOV_DEG) {
    if (!(hfovDeg > 1.0 && hfovDeg < 179.0)) {
      throw new RangeError('horizontal field of view must be between 1 and 179 degrees');
    }
    const f = width / (2.0 * Math.tan((hfovDeg * Math.PI) / 180 / 2.0));
    return Intrinsics.fromFocal(width, height, f);
  }

  /** 3x3 camera matrix K (rows). @returns {number[][]} */
  get matrix() {
    return [
      [this.fx, 0.0, this.cx],
      [0.0, this.fy, this.cy],
      [0.0, 0.0, 1.0],
    ];
  }

  /**
   * Project camera-frame points (N x 3, flat row-major, cm) to pixels (N x 2, flat).
   * @param {ArrayLike<number>} pointsCm
   * @returns {Float64Array}
   */
  project(pointsCm) {
    const n = pointsCm.length / 3;
    const out = new Float64Array(2 * n);
    for (let i = 0; i < n; i++) {
      const x = pointsCm[3 * i], y = pointsCm[3 * i + 1], z = pointsCm[3 * i + 2];
      out[2 * i] = (this.fx * x) / z + this.cx;
      out[2 * i + 1] = (this.fy * y) / z + this.cy;
    }
    return out;
  }

  /**
   * Back-project pixels (N x 2, flat) to rays (N x 3, flat) with z = 1.
   * @param {ArrayLike<number>} pixels
   * @returns {Float64Array}
   */
  rays(pixels) {
    const n = pixels.length / 2;
    const out = new Float64Array(3 * n);
    for (let i = 0; i < n; i++) {
      out[3 * i] = (pixels[2 * i] - this.cx) / this.fx;
      out[3 * i + 1] = (pixels[2 * i + 1] - this.cy) / this.fy;
      out[3 * i + 2] = 1.0;
    }
    return out;
  }
}
