// The built-in calibration / validation dot: a full-window overlay with one dot. Its look is one
// stylesheet (classes wet-dot-overlay, wet-dot), added once per document, so a page can restyle it.

const STYLE_ID = 'webeyetrack-dot-style';
const CSS = `
.wet-dot-overlay { position: fixed; inset: 0; z-index: 2147483647; background: rgba(20, 20, 20, 0.92); cursor: none; }
.wet-dot { position: absolute; width: 20px; height: 20px; margin: -10px 0 0 -10px; border-radius: 50%;
  background: #f33; box-shadow: 0 0 0 4px #fff; }
`;

function ensureStyle(doc) {
  if (doc.getElementById(STYLE_ID)) return;
  const style = doc.createElement('style');
  style.id = STYLE_ID;
  style.textContent = CSS;
  doc.head.appendChild(style);
}

export class DotOverlay {
  /** @param {HTMLElement} [container=document.body] */
  constructor(container = undefined) {
    const doc = container?.ownerDocument ?? document;
    ensureStyle(doc);
    this.root = doc.createElement('div');
    this.root.className = 'wet-dot-overlay';
    this.dot = doc.createElement('div');
    this.dot.className = 'wet-dot';
    this.root.appendChild(this.dot);
    (container ?? doc.body).appendChild(this.root);
  }

  /** Show the dot at a normalised target ((0, 0) centre, [-0.5, 0.5]). @param {[number, number]} target */
  show([x, y]) {
    this.dot.style.left = `${(x + 0.5) * 100}%`;
    this.dot.style.top = `${(y + 0.5) * 100}%`;
  }

  remove() {
    this.root.remove();
  }
}
