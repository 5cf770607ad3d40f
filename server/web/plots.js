// The run page's plots of a run's history (uPlot), per kind:
//   radial      plate force vs plate displacement (paper Fig. 4)
//   deposition  kinetic energy and packing height vs time
//   oedometer   axial stress vs axial strain (Fig. 7); broken-cluster fraction vs
//               strain with the paper's rate of 2, d = 2 eps_a (Fig. 8, section
//               3.3); e and e* vs strain with Eq. 3.3's e* beside (Figs. 9, 11)
// Axes are in the CSV's units (schemas/quantities.json). Each plot exports as PNG
// and SVG. Each plot's container carries data-points (rows plotted) for tests.

import uPlot from 'uplot';
import { h, fmt } from './dom.js';
import { historyQuantity, unitSuffix } from './quantities.js';
import { downloadBlob, plotPng, plotSvg, seriesColour } from './plot_export.js';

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


// The cluster void ratio E0 of Eq. 3.3, always the engine's: the summary's once the
// run has ended, before that the "constants" of its progress records (the engine
// sends them from the compression's start). null while neither exists.
export function engineE0(run) {
  if (Number.isFinite(run?.summary?.E0)) return run.summary.E0;
  const c = run?.progress_detail?.constants?.E0;
  return Number.isFinite(c) ? c : null;
}

// An axis or series label with the column's unit from the contract, as in the CSV
// header: "axial stress σ_a [Pa]".
function lab(q, column, text) {
  return text + unitSuffix(historyQuantity(q, column)?.unit);
}

// What each kind plots: its charts, each axis and series naming the history column
// it shows (and a map of its values, when it shows them transformed). The columns
// are the engine's (GET /run-kinds lists them per kind, GET /runs/{id} per run):
// the page fetches those its charts name, and a series marked optional is drawn
// only when the run has its column. Values are plotted in the CSV's SI units
// (schemas/quantities.json), never rescaled, so an axis says what the CSV says.
// `q` is the contract (GET /quantities).
export function plotSpecs(kind, run, q) {
  if (kind === 'radial')
    return {
      charts: [
        {
          id: 'force-displacement',
          title: 'Plate force vs plate displacement (cf. paper Fig. 4)',
          x: { label: lab(q, 'plate_displacement', 'plate displacement'), column: 'plate_displacement' },
          y: [{ label: lab(q, 'plate_force', 'force') }],
          series: [
            { label: lab(q, 'plate_force', 'upper plate force'), column: 'plate_force' },
            { label: lab(q, 'bottom_plate_force', 'lower plate force'), column: 'bottom_plate_force', dash: [6, 4], optional: true },
          ],
        },
      ],
    };
  if (kind === 'deposition')
    return {
      charts: [
        {
          id: 'kinetic-energy',
          title: 'Kinetic energy vs time',
          x: { label: lab(q, 'time', 'time'), column: 'time' },
          y: [{ label: lab(q, 'kinetic_energy', 'kinetic energy'), log: true }],
          series: [{ label: lab(q, 'kinetic_energy', 'kinetic energy'), column: 'kinetic_energy', map: (v) => (v > 0 ? v : null) }],
        },
        {
          id: 'packing-height',
          title: 'Packing height vs time',
          x: { label: lab(q, 'time', 'time'), column: 'time' },
          y: [{ label: lab(q, 'packing_height', 'packing height') }],
          series: [{ label: lab(q, 'packing_height', 'packing height'), column: 'packing_height' }],
        },
      ],
    };
  if (kind === 'oedometer') {
    return {
      charts: [
        {
          id: 'stress-strain',
          title: 'Axial stress vs axial strain (cf. paper Fig. 7)',
          x: { label: lab(q, 'axial_strain', 'axial strain ε_a = ln(h0/h)'), column: 'axial_strain' },
          y: [{ label: lab(q, 'axial_stress', 'axial stress σ_a') }],
          series: [{ label: lab(q, 'axial_stress', 'σ_a'), column: 'axial_stress' }],
        },
        {
          id: 'broken-fraction',
          title: 'Broken-cluster fraction vs axial strain (cf. paper Fig. 8)',
          note: (r) =>
            'Dashed: the paper\u2019s rate of 2 \u2014 2 % of the clusters newly broken per 1 % of axial strain, ' +
            'd = N_broken/N = 2 \u03b5_a (section 3.3; observed for \u03b5_a in [15 %, 40 %]).' +
            (Number.isFinite(r.summary?.breakage_rate)
              ? ` This run: slope ${fmt(r.summary.breakage_rate, 3)} on [0.15, 0.40].`
              : ''),
          x: { label: lab(q, 'axial_strain', 'axial strain ε_a'), column: 'axial_strain' },
          y: [{ label: lab(q, 'clusters_broken_fraction', 'broken clusters N_broken/N'), range: [0, 1] }],
          series: [
            { label: 'd = N_broken/N (simulated)', column: 'clusters_broken_fraction' },
            {
              label: 'paper: d = 2 ε_a (rate 2)',
              column: 'axial_strain',
              map: (e) => (e === null ? null : Math.min(1, 2 * e)),
              dash: [8, 5],
              color: '#555',
            },
          ],
        },
        {
          id: 'void-ratios',
          title: 'Void ratios e and e* vs axial strain (cf. paper Figs. 9, 11)',
          // Eq. 3.3 is the engine's (history columns void_ratio_star_eq33*), with the
          // engine's E0: the page has no formula of its own.
          note: (r) => {
            const E0 = engineE0(r);
            return 'Eq. 3.3: e* = (e \u2212 (1 \u2212 d) E0) / (1 + (1 \u2212 d) E0), computed by the engine from the simulated e, ' +
              'with the paper\u2019s d = 2 \u03b5_a and with the simulated d; E0 = (\u03c0 R_ext\u00b2 L \u2212 V_s)/V_s of the run\u2019s shells ' +
              (E0 === null ? '(the engine reports it once the compression starts).' : `= ${fmt(E0, 4)} (the engine\u2019s).`);
          },
          x: { label: lab(q, 'axial_strain', 'axial strain ε_a'), column: 'axial_strain' },
          y: [{ label: lab(q, 'void_ratio', 'void ratio') }],
          series: [
            { label: 'e (simulated, Eq. 3.1)', column: 'void_ratio' },
            { label: 'e* (simulated, Eq. 3.2)', column: 'void_ratio_star' },
            { label: 'e* Eq. 3.3, d = 2 ε_a', column: 'void_ratio_star_eq33_paper_d', dash: [8, 5], optional: true },
            { label: 'e* Eq. 3.3, simulated d', column: 'void_ratio_star_eq33', dash: [2, 4], optional: true },
          ],
        },
      ],
    };
  }
  // scene: kinetic energy vs time.
  return {
    charts: [
      {
        id: 'kinetic-energy',
        title: 'Kinetic energy vs time',
        x: { label: lab(q, 'time', 'time'), column: 'time' },
        y: [{ label: lab(q, 'kinetic_energy', 'kinetic energy') }],
        series: [{ label: lab(q, 'kinetic_energy', 'kinetic energy'), column: 'kinetic_energy' }],
      },
    ],
  };
}

// The plots of one run in `container`; update(history) redraws them with every row
// ({columns, rows} of GET /runs/{id}/history).
export class RunPlots {
  constructor(container, run, quantities) {
    this.container = container;
    this.run = run;
    this.spec = plotSpecs(run.kind, run, quantities);
    this.charts = [];
    this.resize = new ResizeObserver(() => this.fit());
    this.resize.observe(container);
  }

  // The columns the charts name that `available` (the run's or its kind's) has.
  columns(available) {
    const named = new Set();
    for (const c of this.spec.charts) for (const a of [c.x, ...c.series]) named.add(a.column);
    return [...named].filter((c) => available.includes(c));
  }

  update(history, run = this.run) {
    this.run = run;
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
      const series = spec.series.filter((s) => !s.optional || index.has(s.column));
      const values = (a) => (a.map ? col(a.column).map(a.map) : col(a.column));
      const data = [values(spec.x), ...series.map(values)];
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
      const note = chart.box.querySelector('.plot-note');
      if (note) note.textContent = typeof spec.note === 'function' ? spec.note(this.run) : spec.note;
    });
  }

  make(spec, series, data, k) {
    const box = h('figure', { class: 'plot', 'data-plot': spec.id });
    const file = `${this.run.id}-${spec.id}`;
    const exportButton = (format) =>
      h('button', {
        type: 'button', class: 'plot-export', 'data-format': format, title: `save this plot as ${format.toUpperCase()}`,
        onclick: async () => {
          const chart = this.charts.find((c) => c.box === box);
          if (!chart) return;
          const blob = format === 'svg' ? plotSvg(chart.plot, spec, chart.series) : await plotPng(chart.plot, spec, chart.series);
          downloadBlob(blob, `${file}.${format}`);
        },
      }, format.toUpperCase());
    const caption = h('figcaption', {}, h('span', { class: 'plot-title' }, spec.title), ' ', h('span', { class: 'plot-count muted' }),
      h('span', { class: 'plot-exports' }, exportButton('png'), exportButton('svg')));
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
          stroke: seriesColour(s, i),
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
    if (spec.note) box.append(h('p', { class: 'plot-note' }, typeof spec.note === 'function' ? spec.note(this.run) : spec.note));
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
