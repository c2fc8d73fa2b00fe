// Gaze heatmap for the demo: 'ok' samples counted in a low-resolution grid over the window, drawn
// on a full-window canvas overlay (the grid upscaled with smoothing, coloured by count / max).

export class GazeHeatmap {
  /**
   * @param {HTMLCanvasElement} canvas  full-window overlay (pointer-events: none)
   * @param {{cols?: number, rows?: number}} [grid]  [48 x 27 cells]
   */
  constructor(canvas, { cols = 48, rows = 27 } = {}) {
    this.canvas = canvas;
    this.cols = cols;
    this.rows = rows;
    this.counts = new Float32Array(cols * rows);
    this.total = 0;
    this.visible = false;
    this._small = document.createElement('canvas');
    this._small.width = cols;
    this._small.height = rows;
  }

  /** Count one normalised point of gaze (x, y in [-0.5, 0.5]; points off the screen are ignored). */
  add(x, y) {
    const c = Math.floor((x + 0.5) * this.cols), r = Math.floor((y + 0.5) * this.rows);
    if (c < 0 || r < 0 || c >= this.cols || r >= this.rows) return;
    this.counts[r * this.cols + c] += 1;
    this.total += 1;
  }

  clear() {
    this.counts.fill(0);
    this.total = 0;
    if (this.visible) this.draw();
  }

  /** Show or hide the overlay. @param {boolean} on */
  setVisible(on) {
    this.visible = on;
    this.canvas.hidden = !on;
    if (on) this.draw();
  }

  /** Redraw (call at most a few times per second). */
  draw() {
    const { canvas } = this;
    if (canvas.width !== innerWidth || canvas.height !== innerHeight) {
      canvas.width = innerWidth;
      canvas.height = innerHeight;
    }
    const small = /** @type {CanvasRenderingContext2D} */ (this._small.getContext('2d'));
    const img = small.createImageData(this.cols, this.rows);
    let max = 0;
    for (const v of this.counts) max = Math.max(max, v);
    for (let i = 0; i < this.counts.length; i++) {
      const a = max ? this.counts[i] / max : 0;
      // transparent -> blue -> yellow -> red
      img.data[4 * i] = Math.round(255 * Math.min(1, 2 * a));
      img.data[4 * i + 1] = Math.round(255 * (a < 0.5 ? a * 1.6 : 1.6 * (1 - a)));
      img.data[4 * i + 2] = Math.round(255 * Math.max(0, 1 - 2 * a));
      img.data[4 * i + 3] = a > 0 ? Math.round(60 + 150 * a) : 0;
    }
    small.putImageData(img, 0, 0);
    const ctx = /** @type {CanvasRenderingContext2D} */ (canvas.getContext('2d'));
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.imageSmoothingEnabled = true;
    ctx.drawImage(this._small, 0, 0, canvas.width, canvas.height);
  }
}
