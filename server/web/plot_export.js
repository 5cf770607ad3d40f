// A run page's plot saved as a file: PNG (the chart as drawn, with its title and
// legend) and SVG (redrawn as vectors from the chart's own data and scales: axes,
// ticks, the axis labels with their units, one polyline per series, the legend).

export const PALETTE = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b'];

export function seriesColour(s, i) {
  return s.color || PALETTE[i % PALETTE.length];
}

// Saves `blob` as `name` (a link to an object URL, clicked).
export function downloadBlob(blob, name) {
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

function esc(t) {
  return String(t).replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;').replace(/"/g, '&quot;');
}

// Tick labels as on the page: 0.001 and 1e-7 alike readable.
function tickText(v) {
  if (v === 0) return '0';
  const a = Math.abs(v);
  return a >= 1e5 || a < 1e-3 ? v.toExponential(1) : String(Number(v.toPrecision(6)));
}

// About `n` round ticks over [lo, hi]: 1, 2 or 5 x 10^k apart; decades on a log axis.
function ticks(lo, hi, log, n = 6) {
  if (!(hi > lo)) return [lo];
  if (log) {
    const out = [];
    for (let e = Math.ceil(Math.log10(lo)); e <= Math.floor(Math.log10(hi)); e++) out.push(10 ** e);
    return out.length ? out : [lo, hi];
  }
  const raw = (hi - lo) / n;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw) || 10 * mag;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}

// The SVG document of uPlot chart `u` drawn from `spec` (plots.js) and its series.
export function plotSvgText(u, spec, series) {
  const W = 800, H = 460, L = 90, R = 24, T = 44, B = 64;
  const legendRows = Math.ceil(series.length / 2);
  const fullH = H + 20 * legendRows + 10;
  const log = !!spec.y[0].log;
  const xs = u.scales.x, ys = u.scales.y;
  const x0 = xs.min, x1 = xs.max;
  const y0 = ys.min, y1 = ys.max;
  const px = (v) => L + ((v - x0) / (x1 - x0 || 1)) * (W - L - R);
  const py = (v) => {
    const t = log ? (Math.log10(v) - Math.log10(y0)) / (Math.log10(y1) - Math.log10(y0) || 1) : (v - y0) / (y1 - y0 || 1);
    return H - B - t * (H - T - B);
  };
  const out = [];
  out.push(`<svg xmlns="http://www.w3.org/2000/svg" width="${W}" height="${fullH}" viewBox="0 0 ${W} ${fullH}" font-family="sans-serif" font-size="12">`);
  out.push(`<rect width="${W}" height="${fullH}" fill="#ffffff"/>`);
  out.push(`<text x="${W / 2}" y="22" text-anchor="middle" font-size="15">${esc(spec.title)}</text>`);
  // Grid and ticks.
  for (const v of ticks(x0, x1, false)) {
    const X = px(v).toFixed(2);
    out.push(`<line x1="${X}" y1="${T}" x2="${X}" y2="${H - B}" stroke="#eeeeee"/>`);
    out.push(`<text x="${X}" y="${H - B + 16}" text-anchor="middle">${esc(tickText(v))}</text>`);
  }
  for (const v of ticks(y0, y1, log)) {
    const Y = py(v).toFixed(2);
    out.push(`<line x1="${L}" y1="${Y}" x2="${W - R}" y2="${Y}" stroke="#eeeeee"/>`);
    out.push(`<text x="${L - 6}" y="${Y}" text-anchor="end" dominant-baseline="middle">${esc(log ? v.toExponential(0) : tickText(v))}</text>`);
  }
  out.push(`<rect x="${L}" y="${T}" width="${W - L - R}" height="${H - T - B}" fill="none" stroke="#333333"/>`);
  out.push(`<text class="x-label" x="${(L + W - R) / 2}" y="${H - B + 40}" text-anchor="middle">${esc(spec.x.label)}</text>`);
  out.push(`<text class="y-label" x="18" y="${(T + H - B) / 2}" text-anchor="middle" transform="rotate(-90 18 ${(T + H - B) / 2})">${esc(spec.y[0].label)}</text>`);
  // Series: polylines over the points inside the scales (gaps bridged, as drawn).
  out.push(`<clipPath id="area"><rect x="${L}" y="${T}" width="${W - L - R}" height="${H - T - B}"/></clipPath>`);
  series.forEach((s, i) => {
    const xd = u.data[0], yd = u.data[i + 1];
    const pts = [];
    for (let k = 0; k < xd.length; k++) {
      const xv = xd[k], yv = yd[k];
      if (xv === null || yv === null || !Number.isFinite(xv) || !Number.isFinite(yv) || (log && yv <= 0)) continue;
      pts.push(`${px(xv).toFixed(2)},${py(yv).toFixed(2)}`);
    }
    const dash = s.dash ? ` stroke-dasharray="${s.dash.join(' ')}"` : '';
    out.push(`<polyline class="series" clip-path="url(#area)" fill="none" stroke="${seriesColour(s, i)}" stroke-width="1.5"${dash} points="${pts.join(' ')}"/>`);
  });
  // Legend.
  series.forEach((s, i) => {
    const X = L + (i % 2) * ((W - L - R) / 2), Y = H + 4 + 20 * Math.floor(i / 2);
    const dash = s.dash ? ` stroke-dasharray="${s.dash.join(' ')}"` : '';
    out.push(`<line x1="${X}" y1="${Y}" x2="${X + 28}" y2="${Y}" stroke="${seriesColour(s, i)}" stroke-width="2"${dash}/>`);
    out.push(`<text x="${X + 34}" y="${Y}" dominant-baseline="middle">${esc(s.label)}</text>`);
  });
  out.push('</svg>');
  return out.join('\n');
}

export function plotSvg(u, spec, series) {
  return new Blob([plotSvgText(u, spec, series)], { type: 'image/svg+xml' });
}

// The chart's canvas (axes, labels and series as uPlot drew them) with the title
// above and the legend below, as a PNG.
export function plotPng(u, spec, series) {
  const src = u.ctx.canvas;
  const ratio = src.width / Math.max(1, u.width);
  const title = 30 * ratio, row = 20 * ratio;
  const rows = Math.ceil(series.length / 2);
  const c = document.createElement('canvas');
  c.width = src.width;
  c.height = Math.round(title + src.height + rows * row + 10 * ratio);
  const ctx = c.getContext('2d');
  ctx.fillStyle = '#ffffff';
  ctx.fillRect(0, 0, c.width, c.height);
  ctx.fillStyle = '#222222';
  ctx.font = `${15 * ratio}px sans-serif`;
  ctx.textAlign = 'center';
  ctx.textBaseline = 'middle';
  ctx.fillText(spec.title, c.width / 2, title / 2);
  ctx.drawImage(src, 0, title);
  ctx.font = `${12 * ratio}px sans-serif`;
  ctx.textAlign = 'left';
  series.forEach((s, i) => {
    const x = 20 * ratio + (i % 2) * (c.width / 2), y = title + src.height + row * (Math.floor(i / 2) + 0.6);
    ctx.strokeStyle = seriesColour(s, i);
    ctx.lineWidth = 2 * ratio;
    ctx.setLineDash((s.dash || []).map((d) => d * ratio));
    ctx.beginPath();
    ctx.moveTo(x, y);
    ctx.lineTo(x + 28 * ratio, y);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = '#222222';
    ctx.fillText(s.label, x + 34 * ratio, y);
  });
  return new Promise((resolve, reject) => c.toBlob((b) => (b ? resolve(b) : reject(new Error('PNG encoding failed'))), 'image/png'));
}
