// Renders the slots of a compile / simulate result into the result views. Each view shows
// what its slot holds, says plainly when a stage is not in this build yet, and never
// invents a value.
import { linePlot, RUN_COLOURS } from './plot.js';

export function h(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (k === 'dataset') Object.assign(e.dataset, v);
    else e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) if (c !== null && c !== undefined && c !== false) e.append(c instanceof Node ? c : String(c));
  return e;
}

export function num(v, digits = 6) {
  if (v === null || v === undefined) return '∞';
  if (!Number.isFinite(v)) return String(v);
  if (Number.isInteger(v) && Math.abs(v) < 1e9) return String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-4 || a >= 1e7)) return v.toExponential(digits - 1);
  return String(+v.toPrecision(digits));
}

const STAGE_NAMES = { derive: 'derivation of A**', synth: 'synthesis (T, eps regions, gains)', verify: 'verification', codegen: 'code generation', sim: 'simulation' };

/** The placeholder shown when a slot is empty: why it is empty. */
export function emptyNotice(result, stage, what) {
  if (!result) return h('p', { class: 'notice' }, 'Compiling…');
  if (!result.ok) return h('p', { class: 'notice' }, `Fix the errors in the spec to see ${what}.`);
  if ((result.pending_stages || []).includes(stage)) {
    return h('p', { class: 'notice pending', dataset: { pending: stage } }, `This build of the playground does not run the ${STAGE_NAMES[stage] || stage} stage yet.`);
  }
  return h('p', { class: 'notice' }, `No ${what} for this spec.`);
}

export function renderProblems(root, result, { onJump, onExplain }) {
  root.replaceChildren();
  if (!result) return;
  const list = result.diagnostics || [];
  if (list.length === 0) {
    root.append(h('p', { class: 'all-clear' }, '✓ No problems: the spec checks.'));
    return;
  }
  for (const d of list) {
    const primary = d.labels.find((l) => l.primary) || d.labels[0];
    const where = primary ? `line ${primary.start_pos.line}, column ${primary.start_pos.column}` : '';
    const item = h('article', { class: `diag ${d.severity}`, dataset: primary ? { line: primary.start_pos.line, column: primary.start_pos.column, code: d.code } : { code: d.code } },
      h('header', {},
        h('span', { class: 'sev' }, d.severity),
        h('button', { class: 'code', title: 'Explain this code', onclick: () => onExplain(d.code, item) }, d.code),
        h('span', { class: 'msg' }, d.message),
        primary ? h('button', { class: 'where', onclick: () => onJump(primary) }, where) : null),
      d.labels.map((l) => h('div', { class: `label ${l.primary ? 'primary' : 'secondary'}` }, h('span', { class: 'lc' }, `${l.start_pos.line}:${l.start_pos.column}`), ' ', l.message)),
      d.notes.map((n) => h('div', { class: 'note' }, h('b', {}, 'note: '), n)),
      d.help ? h('div', { class: 'help' }, h('b', {}, 'help: '), d.help) : null);
    root.append(item);
  }
  if (result.rendered) root.append(h('details', { class: 'rendered' }, h('summary', {}, 'As the command line prints it'), h('pre', {}, result.rendered)));
}

function table(head, rows, cls = '') {
  return h('table', { class: cls }, h('thead', {}, h('tr', {}, head.map((c) => h('th', {}, c)))), h('tbody', {}, rows.map((r) => h('tr', {}, r.map((c) => h('td', {}, c))))));
}

export function renderModel(root, result) {
  root.replaceChildren();
  const m = result && result.model;
  if (!m) { root.append(emptyNotice(result, 'check', 'the model')); return; }
  const names = (xs) => xs.map((s) => s.name).join(', ') || '—';
  root.append(
    h('h2', {}, m.title ? `${m.name} — ${m.title}` : m.name),
    h('dl', { class: 'facts' },
      h('dt', {}, 'form'), h('dd', {}, m.form),
      h('dt', {}, 'states x'), h('dd', {}, `${names(m.states)} (n = ${m.states.length})`),
      h('dt', {}, 'input u'), h('dd', {}, m.input.name),
      h('dt', {}, 'output y'), h('dd', {}, m.output),
      h('dt', {}, 'disturbances'), h('dd', {}, names(m.disturbances)),
      h('dt', {}, 'reference order r'), h('dd', {}, `${m.order} (N = n + r = ${m.augmented_order})`),
      h('dt', {}, 'T'), h('dd', {}, m.t_given ? 'given in the spec (checked, not trusted)' : 'searched'),
      h('dt', {}, 'epsilon'), h('dd', {}, m.epsilon)),
    h('h3', {}, 'Uncertain parameters (the box Q)'),
    m.params.length ? table(['name', 'interval', 'nominal', ''], m.params.map((p) => [
      h('code', {}, p.name), `[${num(p.min)}, ${num(p.max)}]${p.unit ? ' ' + p.unit : ''}`, num(p.nominal), p.description || ''])) : h('p', { class: 'notice' }, 'none: the plant is certain'),
    h('h3', {}, 'Signals'),
    table(['name', 'role', 'unit', ''], [
      ...m.states.map((s) => [h('code', {}, s.name), 'state', s.unit || '', s.description || '']),
      [h('code', {}, m.input.name), 'input', m.input.unit || '', m.input.description || ''],
      ...m.disturbances.map((s) => [h('code', {}, s.name), 'disturbance', s.unit || '', s.description || ''])]),
    h('h3', {}, 'Constants'),
    table(['name', 'value', 'unit', ''], m.consts.map((c) => [h('code', {}, c.name), num(c.value, 7), c.unit || '', c.description || ''])),
    h('h3', {}, 'Scenarios'),
    m.scenarios.length ? table(['name', 'duration', 'step', ''], m.scenarios.map((s) => [h('code', {}, s.name), `${num(s.duration)} s`, `${num(s.step * 1000)} ms`, s.title || ''])) : h('p', { class: 'notice' }, 'none'));
}

function matrix(view, title, numeric) {
  const entries = numeric && view.numeric ? view.numeric : view.entries;
  return h('figure', { class: 'matrix' },
    h('figcaption', {}, title),
    h('div', { class: 'scroll' }, h('table', { class: 'mat' },
      h('thead', {}, h('tr', {}, h('th', {}, ''), view.col_labels.map((c) => h('th', {}, c)))),
      h('tbody', {}, entries.map((row, i) => h('tr', {}, h('th', {}, view.row_labels[i] ?? ''), row.map((x) => h('td', { class: x === '0' ? 'zero' : '' }, x))))))));
}

export function renderDerivation(root, result, state) {
  root.replaceChildren();
  const d = result && result.derivation;
  if (!d) { root.append(emptyNotice(result, 'derive', 'the derivation')); return; }
  const hasNumeric = [d.a_star_star, d.t, d.a_star].some((m) => m && m.numeric);
  if (hasNumeric) {
    root.append(h('label', { class: 'toggle' }, h('input', { type: 'checkbox', checked: state.numeric, onchange: (e) => { state.numeric = e.target.checked; renderDerivation(root, result, state); } }), ' numeric constants'));
  }
  root.append(matrix(d.a_star_star, 'A**(q): coefficients of det(sI − A~ − b~f) = A** [1, f]ᵀ', state.numeric));
  if (d.t) root.append(matrix(d.t, 'T', state.numeric));
  if (d.a_star) root.append(matrix(d.a_star, 'A* ⊂ A**T: the positive antisymmetric staircase', state.numeric));
  if (d.notes.length) root.append(h('ul', { class: 'notes' }, d.notes.map((n) => h('li', {}, n))));
}

function regionBar(region) {
  const finite = region.intervals.flatMap((iv) => [iv.lo, iv.hi]).filter((v) => v !== null && Number.isFinite(v) && v > 0);
  if (region.chosen) finite.push(region.chosen);
  const top = (finite.length ? Math.max(...finite) : 1) * 1.25;
  const W = 320, H = 22, x = (v) => 4 + (Math.min(v, top) / top) * (W - 8);
  const svg = document.createElementNS('http://www.w3.org/2000/svg', 'svg');
  svg.setAttribute('viewBox', `0 0 ${W} ${H}`); svg.setAttribute('class', 'regionbar');
  const add = (name, attrs) => { const e = document.createElementNS(svg.namespaceURI, name); for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v); svg.append(e); return e; };
  add('line', { x1: 4, x2: W - 4, y1: 11, y2: 11, stroke: '#cbd5e1' });
  for (const iv of region.intervals) add('rect', { x: x(iv.lo), y: 5, width: Math.max(1.5, x(iv.hi === null ? top : iv.hi) - x(iv.lo)), height: 12, rx: 3, fill: '#86efac', stroke: '#16a34a' });
  if (region.chosen !== null && region.chosen !== undefined) add('line', { x1: x(region.chosen), x2: x(region.chosen), y1: 1, y2: 21, stroke: '#1d4ed8', 'stroke-width': 2.5 });
  return svg;
}

export function renderDesign(root, result) {
  root.replaceChildren();
  if (!result || (!result.gains && !result.eps_regions && !result.verification)) { root.append(emptyNotice(result, 'synth', 'the design')); return; }
  const v = result.verification;
  if (v) {
    root.append(h('section', { class: `verdict ${v.status}` },
      h('div', { class: 'badge' }, v.status === 'certified' ? '✓ certified' : v.status === 'counterexample' ? '✗ counterexample' : '? undecided'),
      h('div', {}, h('p', {}, v.summary),
        h('p', { class: 'margins' },
          v.spectral_abscissa !== null && v.spectral_abscissa !== undefined ? `worst spectral abscissa ${num(v.spectral_abscissa, 4)}` : '',
          v.damping !== null && v.damping !== undefined ? ` · worst damping ratio ${num(v.damping, 3)}` : '',
          v.worst_q ? ` · at ${v.worst_q.map((q) => `${q.name} = ${num(q.value)}`).join(', ')}` : ''),
        v.details.length ? h('ul', {}, v.details.map((d) => h('li', {}, d))) : null)));
  } else {
    root.append(emptyNotice(result, 'verify', 'the verification'));
  }
  const g = result.gains;
  if (g) {
    root.append(h('section', { class: 'gains' }, h('h3', {}, 'Gains'),
      h('div', { class: 'gain-cards' }, g.values.map((value, i) => h('div', { class: 'gain' }, h('div', { class: 'gain-label' }, g.labels[i] ?? `f${i + 1}`), h('div', { class: 'gain-value' }, num(value, 8))))),
      h('pre', { class: 'law' }, g.law)));
  }
  const eps = result.eps_regions;
  if (eps) {
    root.append(h('section', { class: 'eps' }, h('h3', {}, 'Admissible ε regions (one step at a time)'),
      table(['step', 'admissible region', '', 'chosen', 'binding q'], eps.map((r) => [
        `ε${r.step}`, h('code', { class: 'region' }, r.text), regionBar(r), r.chosen === null || r.chosen === undefined ? '—' : num(r.chosen), r.worst_case || '']), 'eps-table')));
  }
}

export function renderCode(root, result, { onDownload }) {
  root.replaceChildren();
  const files = result && result.generated;
  if (!files || !files.length) { root.append(emptyNotice(result, 'codegen', 'generated code')); return; }
  for (const f of files) {
    root.append(h('section', { class: 'codefile' },
      h('header', {}, h('code', {}, f.file_name), h('button', { onclick: () => onDownload(f) }, 'Download')),
      h('pre', { class: 'rust' }, highlightRust(f.code))));
  }
}

const RUST_KEYWORDS = /\b(?:as|const|crate|else|enum|fn|for|if|impl|in|let|loop|match|mod|mut|pub|return|self|Self|static|struct|super|trait|type|use|where|while)\b/;
/** A light Rust highlighter for the read-only code view. */
function highlightRust(code) {
  const frag = document.createDocumentFragment();
  const re = /(\/\/[^\n]*)|("(?:[^"\\]|\\.)*")|(\b\d[\d_]*(?:\.\d+)?(?:e[+-]?\d+)?(?:_?f64|_?f32|_?usize)?\b)|(\b[A-Za-z_][A-Za-z0-9_]*\b)/g;
  let last = 0;
  for (const m of code.matchAll(re)) {
    if (m.index > last) frag.append(code.slice(last, m.index));
    const cls = m[1] ? 'c' : m[2] ? 's' : m[3] ? 'n' : RUST_KEYWORDS.test(m[4]) ? 'k' : null;
    if (cls) { const s = document.createElement('span'); s.className = cls; s.textContent = m[0]; frag.append(s); } else frag.append(m[0]);
    last = m.index + m[0].length;
  }
  frag.append(code.slice(last));
  return frag;
}

/** Groups each run's traces by panel and draws one plot per panel, runs in colour. */
export function renderSimulation(root, sim) {
  root.replaceChildren();
  if (!sim) return;
  if (sim.error) root.append(h('p', { class: 'notice pending' }, sim.error));
  if (sim.diagnostics && sim.diagnostics.length) {
    root.append(h('div', { class: 'notice pending' }, sim.diagnostics.map((d) => h('div', {}, `${d.severity}[${d.code}]: ${d.message}${d.help ? ` (help: ${d.help})` : ''}`))));
  }
  if (!sim.runs || !sim.runs.length) return;
  const panels = new Map();
  sim.runs.forEach((run, r) => {
    for (const s of run.signals) {
      if (!panels.has(s.panel)) panels.set(s.panel, { unit: s.unit, series: [] });
      panels.get(s.panel).series.push({ label: `${s.name} · ${run.label}`, colour: RUN_COLOURS[r % RUN_COLOURS.length], dashed: s.style === 'reference', t: run.t, values: s.values });
    }
  });
  root.append(h('div', { class: 'legend' }, sim.runs.map((run, r) => h('span', {}, h('i', { style: `background:${RUN_COLOURS[r % RUN_COLOURS.length]}` }), run.label)),
    h('span', {}, h('i', { class: 'dash' }), 'reference')));
  const grid = h('div', { class: 'plots' });
  for (const [name, p] of panels) grid.append(linePlot({ title: name, unit: p.unit, series: p.series }));
  root.append(grid);
}
