// Small SVG line plots for simulation traces: one panel per signal group, one colour per run,
// references dashed. No dependency; points are reduced per pixel column (min and max kept)
// so that long traces stay light without hiding peaks.
const NS = 'http://www.w3.org/2000/svg';
export const RUN_COLOURS = ['#2563eb', '#dc2626', '#059669', '#d97706', '#7c3aed', '#0891b2', '#db2777', '#4b5563'];

function el(name, attrs, parent) {
  const e = document.createElementNS(NS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

/** Nice tick values covering [lo, hi]. */
export function ticks(lo, hi, count = 5) {
  if (!(hi > lo)) { const d = Math.abs(lo) || 1; lo -= d / 2; hi += d / 2; }
  const raw = (hi - lo) / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw) || raw;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return { values: out, lo: Math.min(lo, out[0] ?? lo), hi: Math.max(hi, out[out.length - 1] ?? hi) };
}

function fmt(v) {
  const a = Math.abs(v);
  if (a === 0) return '0';
  if (a >= 1e4 || a < 1e-3) return v.toExponential(1);
  return String(+v.toPrecision(4));
}

/** Per-pixel-column min/max reduction of (t, y) to about 2 * columns points. */
function reduce(t, y, x0, x1, columns) {
  if (t.length <= columns * 2) return t.map((ti, i) => [ti, y[i]]);
  const out = [];
  let col = -1, minI = -1, maxI = -1;
  const flush = () => { if (col >= 0) { const a = Math.min(minI, maxI), b = Math.max(minI, maxI); out.push([t[a], y[a]]); if (b !== a) out.push([t[b], y[b]]); } };
  for (let i = 0; i < t.length; i++) {
    const c = Math.floor(((t[i] - x0) / (x1 - x0 || 1)) * columns);
    if (c !== col) { flush(); col = c; minI = maxI = i; }
    if (y[i] < y[minI]) minI = i;
    if (y[i] > y[maxI]) maxI = i;
  }
  flush();
  return out;
}

/**
 * Draws one panel. `series`: [{label, colour, dashed, t, values}].
 * Returns the <svg> element (class robc-plot).
 */
export function linePlot({ title, unit, series, width = 440, height = 190 }) {
  const m = { l: 58, r: 12, t: 26, b: 30 };
  const svg = el('svg', { viewBox: `0 0 ${width} ${height}`, class: 'robc-plot', role: 'img', 'aria-label': title });
  el('rect', { x: 0, y: 0, width, height, fill: '#fff' }, svg);
  const finite = (v) => Number.isFinite(v);
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const s of series) {
    for (const v of s.t) { if (v < x0) x0 = v; if (v > x1) x1 = v; }
    for (const v of s.values) if (finite(v)) { if (v < y0) y0 = v; if (v > y1) y1 = v; }
  }
  if (!finite(x0)) { x0 = 0; x1 = 1; }
  if (!finite(y0)) { y0 = -1; y1 = 1; }
  const pad = (y1 - y0) * 0.06; const yt = ticks(y0 - pad, y1 + pad); const xt = ticks(x0, x1, 8);
  const [X0, X1, Y0, Y1] = [xt.lo, xt.hi, yt.lo, yt.hi];
  const pw = width - m.l - m.r, ph = height - m.t - m.b;
  const sx = (x) => m.l + ((x - X0) / (X1 - X0 || 1)) * pw;
  const sy = (y) => m.t + ph - ((y - Y0) / (Y1 - Y0 || 1)) * ph;
  const grid = el('g', { class: 'grid' }, svg);
  for (const v of yt.values) {
    el('line', { x1: m.l, x2: m.l + pw, y1: sy(v), y2: sy(v), stroke: v === 0 ? '#cbd5e1' : '#eef2f7' }, grid);
    el('text', { x: m.l - 6, y: sy(v) + 4, 'text-anchor': 'end', class: 'tick' }, grid).textContent = fmt(v);
  }
  for (const v of xt.values) {
    el('line', { x1: sx(v), x2: sx(v), y1: m.t, y2: m.t + ph, stroke: '#eef2f7' }, grid);
    el('text', { x: sx(v), y: m.t + ph + 16, 'text-anchor': 'middle', class: 'tick' }, grid).textContent = fmt(v);
  }
  el('rect', { x: m.l, y: m.t, width: pw, height: ph, fill: 'none', stroke: '#94a3b8' }, svg);
  el('text', { x: m.l, y: 16, class: 'plot-title' }, svg).textContent = unit ? `${title} [${unit}]` : title;
  el('text', { x: m.l + pw, y: height - 4, 'text-anchor': 'end', class: 'tick' }, svg).textContent = 't [s]';
  const clip = `clip${Math.random().toString(36).slice(2)}`;
  el('rect', { x: m.l, y: m.t, width: pw, height: ph }, el('clipPath', { id: clip }, el('defs', {}, svg)));
  const lines = el('g', { 'clip-path': `url(#${clip})` }, svg);
  for (const s of series) {
    const pts = reduce(s.t, s.values, X0, X1, Math.round(pw));
    let d = '', pen = false;
    for (const [x, y] of pts) {
      if (!finite(y)) { pen = false; continue; }
      d += `${pen ? 'L' : 'M'}${sx(x).toFixed(1)} ${sy(y).toFixed(1)}`; pen = true;
    }
    el('path', { d, fill: 'none', stroke: s.colour, 'stroke-width': s.dashed ? 1.2 : 1.5, 'stroke-dasharray': s.dashed ? '5 4' : 'none', class: 'trace' }, lines)
      .appendChild(el('title', {})).textContent = s.label;
  }
  return svg;
}
