// The run page's plots of a run's history (uPlot), per kind:
//   radial      plate force vs plate displacement (paper Fig. 4)
//   deposition  kinetic energy and packing height vs time
//   oedometer   axial stress vs axial strain (Fig. 7); broken-cluster fraction vs
//               strain with the paper's rate of 2, d = 2 eps_a (Fig. 8, section
//               3.3); e and e* vs strain with Eq. 3.3's e* beside (Figs. 9, 11)
// Each plot's container carries data-points (rows plotted) for tests and tools.

import uPlot from 'uplot';
import { h, fmt } from './dom.js';

// Tick labels: 0.001 and 1e-7 alike readable; a log axis labels its decades only.
function ticks(log) {
  return (u, splits) =>
    splits.map((v) => {
      if (v === null || v === undefined) return '';
      if (log) return Number.isInteger(Math.round(Math.log10(v) * 1e6) / 1e6) ? v.toExponential(0) : '';
      if (v === 0) return '0';
      const a = Math.abs(v);
      return a >= 1e5 || a < 1e-3 ? v.toExponential(1) : String(Number(v.toPrecision(6)));
    });
}

const palette = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b'];

// Eq. 3.3: e*(d) = (e - (1 - d) E0) / (1 + (1 - d) E0), E0 = R_int^2 / (R_ext^2 - R_int^2).
export function eStarEq33(e, d, E0) {
  if (e === null || d === null || !Number.isFinite(e) || !Number.isFinite(d)) return null;
  const k = (1 - Math.min(1, Math.max(0, d))) * E0;
  return (e - k) / (1 + k);
}

// The cluster void ratio E0 of the run's shells (its summary's when there is one).
export function clusterVoidRatio(run) {
  if (Number.isFinite(run.summary?.E0)) return run.summary.E0;
  const shell = run.spec?.shell || {};
  const ro = shell.outer_radius ?? 0.0085;
  const ri = shell.inner_radius ?? 0.0061;
  return (ri * ri) / (ro * ro - ri * ri);
}

// What each kind plots: the history columns it needs, and its charts built from the
// columns (col(name) -> array, index-aligned with the rows).
export function plotSpecs(kind, run) {
  if (kind === 'radial')
    return {
      columns: ['plate_displacement', 'plate_force', 'bottom_plate_force'],
      charts: [
        {
          id: 'force-displacement',
          title: 'Plate force vs plate displacement (cf. paper Fig. 4)',
          x: { label: 'plate displacement (mm)', data: (c) => c('plate_displacement').map((v) => (v === null ? null : v * 1e3)) },
          y: [{ label: 'force (N)' }],
          series: [
            { label: 'upper plate force (N)', data: (c) => c('plate_force') },
            { label: 'lower plate force (N)', data: (c) => c('bottom_plate_force'), dash: [6, 4], optional: 'bottom_plate_force' },
          ],
        },
      ],
    };
  if (kind === 'deposition')
    return {
      columns: ['time', 'kinetic_energy', 'packing_height'],
      charts: [
        {
          id: 'kinetic-energy',
          title: 'Kinetic energy vs time',
          x: { label: 'time (s)', data: (c) => c('time') },
          y: [{ label: 'kinetic energy (J)', log: true }],
          series: [{ label: 'kinetic energy (J)', data: (c) => c('kinetic_energy').map((v) => (v > 0 ? v : null)) }],
        },
        {
          id: 'packing-height',
          title: 'Packing height vs time',
          x: { label: 'time (s)', data: (c) => c('time') },
          y: [{ label: 'packing height (mm)' }],
          series: [{ label: 'packing height (mm)', data: (c) => c('packing_height').map((v) => (v === null ? null : v * 1e3)) }],
        },
      ],
    };
  if (kind === 'oedometer') {
    const E0 = clusterVoidRatio(run);
    return {
      columns: ['axial_strain', 'axial_stress', 'clusters_broken_fraction', 'void_ratio', 'void_ratio_star'],
      charts: [
        {
          id: 'stress-strain',
          title: 'Axial stress vs axial strain (cf. paper Fig. 7)',
          x: { label: 'axial strain ε_a = ln(h0/h) (-)', data: (c) => c('axial_strain') },
          y: [{ label: 'axial stress σ_a (kPa)' }],
          series: [{ label: 'σ_a (kPa)', data: (c) => c('axial_stress').map((v) => (v === null ? null : v / 1e3)) }],
        },
        {
          id: 'broken-fraction',
          title: 'Broken-cluster fraction vs axial strain (cf. paper Fig. 8)',
          note:
            'Dashed: the paper\u2019s rate of 2 \u2014 2 % of the clusters newly broken per 1 % of axial strain, ' +
            'd = N_broken/N = 2 \u03b5_a (section 3.3; observed for \u03b5_a in [15 %, 40 %]).' +
            (Number.isFinite(run.summary?.breakage_rate)
              ? ` This run: slope ${fmt(run.summary.breakage_rate, 3)} on [0.15, 0.40].`
              : ''),
          x: { label: 'axial strain ε_a (-)', data: (c) => c('axial_strain') },
          y: [{ label: 'broken clusters N_broken/N (-)', range: [0, 1] }],
          series: [
            { label: 'd = N_broken/N (simulated)', data: (c) => c('clusters_broken_fraction') },
            {
              label: 'paper: d = 2 ε_a (rate 2)',
              data: (c) => c('axial_strain').map((e) => (e === null ? null : Math.min(1, 2 * e))),
              dash: [8, 5],
              color: '#555',
            },
          ],
        },
        {
          id: 'void-ratios',
          title: 'Void ratios e and e* vs axial strain (cf. paper Figs. 9, 11)',
          note:
            `Eq. 3.3: e* = (e \u2212 (1 \u2212 d) E0) / (1 + (1 \u2212 d) E0), E0 = R_int\u00b2/(R_ext\u00b2 \u2212 R_int\u00b2) = ${fmt(E0, 4)}, ` +
            'from the simulated e, with the paper\u2019s d = 2 \u03b5_a and with the simulated d.',
          x: { label: 'axial strain ε_a (-)', data: (c) => c('axial_strain') },
          y: [{ label: 'void ratio (-)' }],
          series: [
            { label: 'e (simulated, Eq. 3.1)', data: (c) => c('void_ratio') },
            { label: 'e* (simulated, Eq. 3.2)', data: (c) => c('void_ratio_star') },
            {
              label: 'e* Eq. 3.3, d = 2 ε_a',
              data: (c) => c('void_ratio').map((e, i) => eStarEq33(e, c('axial_strain')[i] === null ? null : 2 * c('axial_strain')[i], E0)),
              dash: [8, 5],
            },
            {
              label: 'e* Eq. 3.3, simulated d',
              data: (c) => c('void_ratio').map((e, i) => eStarEq33(e, c('clusters_broken_fraction')[i], E0)),
              dash: [2, 4],
            },
          ],
        },
      ],
    };
  }
  // scene: kinetic energy and contacts vs time.
  return {
    columns: ['time', 'kinetic_energy', 'contacts'],
    charts: [
      {
        id: 'kinetic-energy',
        title: 'Kinetic energy vs time',
        x: { label: 'time (s)', data: (c) => c('time') },
        y: [{ label: 'kinetic energy (J)' }],
        series: [{ label: 'kinetic energy (J)', data: (c) => c('kinetic_energy') }],
      },
    ],
  };
}

// The plots of one run in `container`; update(history) redraws them with every row
// ({columns, rows} of GET /runs/{id}/history).
export class RunPlots {
  constructor(container, run) {
    this.container = container;
    this.spec = plotSpecs(run.kind, run);
    this.charts = [];
    this.resize = new ResizeObserver(() => this.fit());
    this.resize.observe(container);
  }

  columns() {
    return this.spec.columns;
  }

  update(history) {
    const index = new Map(history.columns.map((n, i) => [n, i]));
    const cache = new Map();
    const col = (name) => {
      if (!cache.has(name)) {
        const i = index.get(name);
        cache.set(name, history.rows.map((r) => (i === undefined ? null : r[i] ?? null)));
      }
      return cache.get(name);
    };
    const rows = history.rows.length;
    this.spec.charts.forEach((spec, k) => {
      const series = spec.series.filter((s) => !s.optional || index.has(s.optional));
      const data = [spec.x.data(col), ...series.map((s) => s.data(col))];
      let chart = this.charts[k];
      if (!chart || chart.series.length !== series.length) {
        chart?.plot.destroy();
        chart?.box.remove();
        chart = this.make(spec, series, data, k);
        this.charts[k] = chart;
      } else {
        chart.plot.setData(data);
      }
      chart.box.dataset.points = String(rows);
      chart.box.querySelector('.plot-count').textContent = `${rows} point${rows === 1 ? '' : 's'}`;
    });
  }

  make(spec, series, data, k) {
    const box = h('figure', { class: 'plot', 'data-plot': spec.id });
    const caption = h('figcaption', {}, h('span', { class: 'plot-title' }, spec.title), ' ', h('span', { class: 'plot-count muted' }));
    box.append(caption);
    const at = this.container.children[k];
    this.container.insertBefore(box, at || null);
    const yScale = spec.y[0];
    const opts = {
      width: Math.max(320, box.clientWidth || this.container.clientWidth || 640),
      height: 300,
      scales: {
        x: { time: false },
        y: yScale.log ? { distr: 3 } : yScale.range ? { range: yScale.range } : {},
      },
      axes: [
        { label: spec.x.label, stroke: '#333', grid: { stroke: '#eee' }, values: ticks(false) },
        { label: yScale.label, stroke: '#333', grid: { stroke: '#eee' }, size: 70, values: ticks(!!yScale.log) },
      ],
      series: [
        { label: spec.x.label, value: (u, v) => (v === null ? '' : fmt(v)) },
        ...series.map((s, i) => ({
          label: s.label,
          stroke: s.color || palette[i % palette.length],
          width: 1.5,
          dash: s.dash,
          points: { show: false },
          spanGaps: true,
          value: (u, v) => (v === null ? '' : fmt(v)),
        })),
      ],
      legend: { live: true },
    };
    const plot = new uPlot(opts, data, box);
    box.uplot = plot; // for tests and the console: the chart's own data
    if (spec.note) box.append(h('p', { class: 'plot-note' }, spec.note));
    return { box, plot, series };
  }

  fit() {
    for (const c of this.charts) {
      const w = Math.max(320, c.box.clientWidth);
      if (Math.abs(c.plot.width - w) > 2) c.plot.setSize({ width: w, height: 300 });
    }
  }

  destroy() {
    this.resize.disconnect();
    for (const c of this.charts) c.plot.destroy();
  }
}
