// robc playground: editor, worker-backed compile on every edit, result views, URL sharing.
import { EditorView, keymap, lineNumbers, highlightActiveLine, highlightActiveLineGutter, drawSelection, highlightSpecialChars } from '@codemirror/view';
import { EditorState } from '@codemirror/state';
import { defaultKeymap, history, historyKeymap, indentWithTab } from '@codemirror/commands';
import { syntaxHighlighting, bracketMatching, indentOnInput } from '@codemirror/language';
import { searchKeymap, highlightSelectionMatches } from '@codemirror/search';
import { lintGutter, setDiagnostics } from '@codemirror/lint';
import { robcLanguage, robcHighlight } from './lang.js';
import { RobcClient } from './robc-client.js';
import { sourceFromLocation, writeLocation } from './share.js';
import { h, renderProblems, renderModel, renderDerivation, renderDesign, renderCode, renderSimulation } from './views.js';

const DEBOUNCE_MS = 25;
const $ = (id) => document.getElementById(id);

const state = {
  compile: null, // last compile result
  compiledSource: null,
  sim: null,
  examples: [],
  editAt: null, // performance.now() of the first edit not yet reflected in the views
  timings: { compileMs: null, editToResultMs: null, history: [] },
  derivation: { numeric: true },
  tab: null,
  compiles: 0, // compile results shown so far
};

const client = new RobcClient({
  onRestart: (cause) => {
    const msg = cause && cause.panic ? `robc panicked: ${cause.panic}` : `robc stopped: ${(cause && cause.error) || 'unknown error'}`;
    banner(`${msg}. A fresh compiler instance was started; your spec is untouched.`);
  },
});

function banner(text) {
  const b = $('banner');
  b.textContent = text;
  b.hidden = false;
}

// ---- editor ------------------------------------------------------------------------------
let compileTimer = null;
let shareTimer = null;
let inFlight = false;
let queued = false;

const view = new EditorView({
  parent: $('editor'),
  state: EditorState.create({
    doc: '',
    extensions: [
      lineNumbers(), highlightActiveLineGutter(), highlightSpecialChars(), history(), drawSelection(),
      indentOnInput(), bracketMatching(), highlightActiveLine(), highlightSelectionMatches(),
      robcLanguage, syntaxHighlighting(robcHighlight), lintGutter(),
      keymap.of([...defaultKeymap, ...historyKeymap, ...searchKeymap, indentWithTab]),
      EditorView.updateListener.of((u) => { if (u.docChanged) onEdit(); }),
      EditorView.theme({ '&': { height: '100%' }, '.cm-scroller': { fontFamily: 'var(--mono)' } }),
    ],
  }),
});

function source() { return view.state.doc.toString(); }

function setSource(text) {
  view.dispatch({ changes: { from: 0, to: view.state.doc.length, insert: text } });
}

function onEdit() {
  if (state.editAt === null) state.editAt = performance.now();
  $('status').className = 'status busy';
  clearTimeout(compileTimer);
  compileTimer = setTimeout(runCompile, DEBOUNCE_MS);
  clearTimeout(shareTimer);
  shareTimer = setTimeout(() => writeLocation(source()), 300);
}

async function runCompile() {
  if (inFlight) { queued = true; return; }
  inFlight = true;
  const text = source();
  // The worker may design for a while (the limit-aware search simulates): say so.
  $('status').className = 'status busy';
  $('status').textContent = 'designing…';
  const reply = await client.request('compile', { source: text });
  inFlight = false;
  if (reply.ok) {
    state.compile = reply.result;
    state.compiledSource = text;
    state.timings.compileMs = reply.ms;
    showCompile(text === source());
  } else {
    $('status').className = 'status error';
    $('status').textContent = reply.panic ? 'compiler panicked' : 'compiler error';
    banner(reply.panic ? `robc panicked: ${reply.panic}` : `robc failed: ${reply.error}`);
  }
  if (queued) { queued = false; runCompile(); }
}

function showCompile(current) {
  const r = state.compile;
  if (current) {
    const diags = [];
    for (const d of r.diagnostics) {
      const l = d.labels.find((x) => x.primary) || d.labels[0];
      if (!l) continue;
      const to = Math.max(l.end_pos.utf16, l.start_pos.utf16);
      diags.push({ from: l.start_pos.utf16, to, severity: d.severity === 'note' ? 'info' : d.severity, source: d.code, message: d.message + (d.help ? `\nhelp: ${d.help}` : '') });
    }
    view.dispatch(setDiagnostics(view.state, diags));
  }
  const errors = r.diagnostics.filter((d) => d.severity === 'error').length;
  const warnings = r.diagnostics.filter((d) => d.severity === 'warning').length;
  const status = $('status');
  status.className = `status ${errors ? 'error' : warnings ? 'warn' : 'ok'}`;
  status.textContent = errors ? `${errors} error${errors > 1 ? 's' : ''}` : warnings ? `${warnings} warning${warnings > 1 ? 's' : ''}` : `✓ ${r.stages.join(' → ')}`;
  $('count-problems').textContent = r.diagnostics.length ? String(r.diagnostics.length) : '';
  $('count-problems').className = `count ${errors ? 'error' : warnings ? 'warn' : ''}`;

  renderProblems($('view-problems'), r, { onJump: jumpTo, onExplain: explain });
  renderModel($('view-model'), r);
  renderDerivation($('view-derivation'), r, state.derivation);
  renderDesign($('view-design'), r);
  renderCode($('view-code'), r, { onDownload: download });
  fillScenarios(r);
  $('download').disabled = !(r.generated && r.generated.length);

  if (current && state.editAt !== null) {
    const ms = performance.now() - state.editAt;
    state.editAt = null;
    state.timings.editToResultMs = ms;
    state.timings.history.push({ compileMs: state.timings.compileMs, editToResultMs: ms });
  }
  const t = state.timings;
  $('timing').textContent = `${r.model ? r.model.name + ': ' : ''}compile ${t.compileMs.toFixed(1)} ms` + (t.editToResultMs !== null ? ` · edit → results ${t.editToResultMs.toFixed(0)} ms` : '');
  if (!state.tab) selectTab(errors ? 'problems' : r.gains ? 'design' : 'model');
  state.compiles += 1;
  document.body.dataset.compiled = String(state.compiles);
}

function jumpTo(label) {
  const pos = Math.min(label.start_pos.utf16, view.state.doc.length);
  view.dispatch({ selection: { anchor: pos, head: Math.min(label.end.utf16, view.state.doc.length) }, scrollIntoView: true });
  view.focus();
}

async function explain(code, item) {
  const reply = await client.request('explain', { code });
  if (!reply.ok || !reply.result) return;
  let box = item.querySelector('.explain');
  if (box) { box.remove(); return; }
  box = h('pre', { class: 'explain' }, reply.result);
  item.append(box);
}

function download(file) {
  const url = URL.createObjectURL(new Blob([file.code], { type: 'text/rust' }));
  const a = h('a', { href: url, download: file.file_name.split('/').pop() });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

// ---- tabs ------------------------------------------------------------------------------
function selectTab(name) {
  state.tab = name;
  for (const b of document.querySelectorAll('.tabs button')) b.setAttribute('aria-selected', String(b.dataset.tab === name));
  for (const v of document.querySelectorAll('.view')) v.hidden = v.id !== `view-${name}`;
}
for (const b of document.querySelectorAll('.tabs button')) b.addEventListener('click', () => selectTab(b.dataset.tab));

// ---- simulation ------------------------------------------------------------------------
function fillScenarios(r) {
  const select = $('scenario');
  const names = r.model ? r.model.scenarios.map((s) => s.name) : [];
  const current = select.value;
  if (select.dataset.names !== names.join('\n')) {
    select.replaceChildren(...(r.model ? r.model.scenarios : []).map((s) => h('option', { value: s.name }, s.title ? `${s.name} — ${s.title}` : s.name)));
    select.dataset.names = names.join('\n');
    if (names.includes(current)) select.value = current;
  }
  $('run').disabled = !r.ok || names.length === 0;
}

async function runSimulation() {
  const out = $('sim-output');
  $('run').disabled = true;
  $('sim-status').textContent = 'simulating…';
  const typed = $('gains').value.trim();
  const gains = typed ? typed.split(/[\s,;]+/).filter(Boolean).map(Number) : null;
  if (gains && gains.some((g) => !Number.isFinite(g))) {
    $('sim-status').textContent = 'gains must be numbers separated by commas';
    $('run').disabled = false;
    return;
  }
  const reply = await client.request('simulate', { source: source(), scenario: $('scenario').value, gains });
  $('run').disabled = false;
  if (!reply.ok) { $('sim-status').textContent = reply.panic ? `panicked: ${reply.panic}` : reply.error; return; }
  state.sim = reply.result;
  state.timings.simulateMs = reply.ms;
  const r = reply.result;
  const problems = r.diagnostics.map((d) => `${d.code}: ${d.message}`).join('; ');
  $('sim-status').textContent = r.ok ? `${r.runs.length} run(s) in ${reply.ms.toFixed(0)} ms${gains ? ' with the gains given' : ''}` : (r.error || problems || 'the spec has errors');
  renderSimulation(out, reply.result);
}
$('run').addEventListener('click', runSimulation);

// ---- header ----------------------------------------------------------------------------
$('examples').addEventListener('change', (e) => {
  const ex = state.examples.find((x) => x.name === e.target.value);
  if (ex) { setSource(ex.source); state.sim = null; $('sim-output').replaceChildren(); }
});
$('share').addEventListener('click', async () => {
  const url = await writeLocation(source());
  try { await navigator.clipboard.writeText(url); $('share').textContent = 'Link copied'; } catch { $('share').textContent = 'Link in address bar'; }
  setTimeout(() => { $('share').textContent = 'Share link'; }, 1500);
});
$('download').addEventListener('click', () => { for (const f of (state.compile && state.compile.generated) || []) download(f); });
$('banner').addEventListener('click', () => { $('banner').hidden = true; });

// ---- start -----------------------------------------------------------------------------
async function start() {
  const [ex, ver] = await Promise.all([client.request('examples'), client.request('version')]);
  state.examples = ex.ok ? ex.result : [];
  $('version').textContent = ver.ok ? `robc ${ver.result}` : '';
  $('examples').replaceChildren(h('option', { value: '' }, 'Examples…'), ...state.examples.map((x) => h('option', { value: x.name }, x.file)));
  const fromUrl = await sourceFromLocation();
  const f16 = state.examples.find((x) => x.name === 'f16') || state.examples[0];
  if (fromUrl !== null) setSource(fromUrl);
  else if (f16) { setSource(f16.source); $('examples').value = f16.name; }
  else runCompile();
}

// Hooks for the browser test (wasm/tests/playground.mjs) and for curious users.
window.robcPlayground = { view, state, client, setSource, source, selectTab, runSimulation, views: { renderDesign, renderDerivation, renderCode, renderSimulation } };
start();
