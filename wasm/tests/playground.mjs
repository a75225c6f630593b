// Browser test of the robc playground in real headless Chromium (Debian's /usr/bin/chromium,
// driven by playwright-core; no browser is downloaded). Run by wasm/test.sh after a build.
//
// Checks: the page loads, F-16 is preloaded and compiles without errors, every example
// compiles, and to the gains of `robc compile --emit json` bit for bit (the f64 values of the
// worker's compile result, not the rounded text on the page; the robc binary is $ROBC,
// default target/debug/robc), an introduced error is reported at the right line (problems
// list and inline in the editor), the URL reproduces the source, a panic is survived. Once
// the later stages are wired in, also: the F-16 gains 4450, 2250, 0, -300, the eps regions,
// the verification, the derivation, the simulation plot and the generated code. Those checks run when the compile
// result has the slot; ROBC_REQUIRE_FULL=1 makes them unconditional (the lead sets it in
// scripts/test-all.sh once everything is wired).
//
// Measures the .wasm size (raw and gzipped) and the time from an edit to the results for
// f16; prints them, writes wasm/dist/performance.json, and with ROBC_UPDATE_PERF=1 rewrites
// the playground section of docs/performance.md.
import { chromium } from 'playwright-core';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';
import { serve, DIST } from './serve.mjs';

const HERE = path.dirname(new URL(import.meta.url).pathname);
const ROOT = path.resolve(HERE, '..', '..');
const SHOTS = path.resolve(HERE, '..', 'screenshots');
const REQUIRE_FULL = process.env.ROBC_REQUIRE_FULL === '1';
const CHROMIUM = process.env.ROBC_CHROMIUM || '/usr/bin/chromium';
const ROBC = process.env.ROBC || path.join(ROOT, 'target', 'debug', 'robc');
// The playground compiles an example with the full default design in the worker (seconds in
// wasm, more on a loaded machine): generous, but bounded. The page's own limit per request
// (RobcClient, 30 s) still applies; a restart of the worker ends the wait early.
const EXAMPLE_TIMEOUT_MS = 120000;
fs.mkdirSync(SHOTS, { recursive: true });

let passed = 0, failed = 0, skipped = 0;
function check(name, ok, detail = '') {
  if (ok) { passed++; console.log(`  ok    ${name}`); } else { failed++; console.log(`  FAIL  ${name}${detail ? `: ${detail}` : ''}`); }
  return ok;
}
function skip(name, why) {
  if (REQUIRE_FULL) return check(name, false, `required by ROBC_REQUIRE_FULL=1 but ${why}`);
  skipped++; console.log(`  skip  ${name} (${why})`);
  return false;
}
/** The bits of each f64 as 16 hex digits (a non-number, e.g. a non-finite gain serialised as
 *  null, as its String): equal strings are equal bits, -0 and 0 differ. Also run in the page. */
function f64Bits(values) {
  const f = new Float64Array(1);
  const u = new BigUint64Array(f.buffer);
  return values.map((v) => { if (typeof v !== 'number') return String(v); f[0] = v; return u[0].toString(16).padStart(16, '0'); });
}
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s.length ? s[Math.floor((s.length - 1) / 2)] : NaN; };

const wasmFile = path.join(DIST, 'pkg', 'robc_wasm_bg.wasm');
const raw = fs.statSync(wasmFile).size;
const gz = zlib.gzipSync(fs.readFileSync(wasmFile), { level: 9 }).length;

// The CLI's gains for every examples/*.rt, computed before the browser starts so that the
// native runs do not share the cores with the page's timings. JSON.parse reads the shortest
// round-trip decimals robc prints back to the same f64 bits.
const exampleFiles = fs.readdirSync(path.join(ROOT, 'examples')).filter((f) => f.endsWith('.rt')).sort();
const cliGains = new Map();
for (const file of exampleFiles) {
  try {
    const out = execFileSync(ROBC, ['compile', '--emit', 'json', path.join('examples', file)],
      { cwd: ROOT, encoding: 'utf8', maxBuffer: 256 << 20, timeout: 300000, stdio: ['ignore', 'pipe', 'pipe'] });
    const json = JSON.parse(out);
    cliGains.set(file, Array.isArray(json.gains) ? { values: json.gains } : { error: 'no gains array in the JSON' });
  } catch (error) {
    cliGains.set(file, { error: `${ROBC} compile --emit json examples/${file} failed: ${String(error && (error.stderr || error.message) || error).slice(0, 400)}` });
  }
}

const { server, url } = await serve(DIST, 0);
const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'robc-chromium-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: CHROMIUM,
  headless: true,
  acceptDownloads: true,
  viewport: { width: 1440, height: 900 },
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run'],
});
const pageErrors = [];
const perf = { wasm_bytes: raw, wasm_gzip_bytes: gz };

async function openPage(address) {
  const page = await context.newPage();
  page.on('pageerror', (e) => pageErrors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(m.text()); });
  const t0 = Date.now();
  await page.goto(address);
  await page.waitForFunction(() => Number(document.body.dataset.compiled || 0) >= 1, null, { timeout: 60000 });
  perf.load_to_first_result_ms = Date.now() - t0;
  return page;
}
const shot = (page, name) => page.screenshot({ path: path.join(SHOTS, name) });
const tab = (page, name) => page.evaluate((n) => window.robcPlayground.selectTab(n), name);
const compileResult = (page) => page.evaluate(() => window.robcPlayground.state.compile);

/** Replaces the source and resolves once the views show the result for exactly that text. */
async function setSourceAndWait(page, text) {
  await page.evaluate((t) => window.robcPlayground.setSource(t), text);
  await page.waitForFunction((t) => { const s = window.robcPlayground.state; return s.compiledSource === t && s.editAt === null; }, text, { timeout: 30000 });
  return compileResult(page);
}

try {
  console.log(`robc playground browser test (${url}, ${CHROMIUM})`);
  const page = await openPage(url);
  const examples = await page.evaluate(() => window.robcPlayground.state.examples);
  const f16 = examples.find((e) => e.name === 'f16');
  check('examples are embedded and f16 is among them', !!f16, `examples: ${examples.map((e) => e.name).join(', ') || 'none'}`);
  const doc = await page.evaluate(() => window.robcPlayground.source());
  check('the F-16 spec is preloaded in the editor', !!f16 && doc === f16.source);
  let r = await compileResult(page);
  check('F-16 compiles without diagnostics', r.ok && r.diagnostics.length === 0, r.rendered);
  check('the status shows success', (await page.getAttribute('#status', 'class')).includes('ok'));
  const highlighted = await page.locator('.cm-content span').count();
  check('the editor highlights the syntax', highlighted > 20, `${highlighted} highlighted spans`);
  await tab(page, 'model');
  check('the model view lists the uncertain parameters', (await page.locator('#view-model table').count()) >= 3);
  await shot(page, '01-f16-model.png');

  // ---- later stages: conditional until the lead wires them in (ROBC_REQUIRE_FULL=1) ------
  if (r.gains) {
    await tab(page, 'design');
    const gains = (await page.locator('.gain-value').allTextContents()).map(Number);
    const want = [4450, 2250, 0, -300];
    check('the F-16 gains 4450, 2250, 0, -300 appear', want.length === gains.length && want.every((g, i) => Math.abs(g - gains[i]) <= 1e-6 * Math.max(1, Math.abs(g))), `shown: ${gains.join(', ')}`);
    check('the control law is shown', (await page.textContent('.law')).includes('4450'));
  } else skip('the F-16 gains 4450, 2250, 0, -300 appear', 'the compile result has no gains slot');
  if (r.eps_regions) {
    await tab(page, 'design');
    const rows = await page.locator('.eps-table tbody tr').count();
    const text = (await page.locator('.eps-table').textContent()) || '';
    check('the F-16 eps regions appear (3 steps)', rows === 3, `${rows} rows`);
    check('step 2 region (0, 0.124639...) U (1.15601..., 1.9) appears', text.includes('0.124639') && text.includes('1.15601') && text.includes('1.9'), text);
    check('step 3 bound 0.000446... appears', text.includes('0.000446') || text.includes('4.46'), text);
  } else skip('the F-16 eps regions appear', 'the compile result has no eps_regions slot');
  if (r.verification) {
    check('the F-16 design is certified', r.verification.status === 'certified' && (await page.textContent('.verdict .badge')).includes('certified'), r.verification.summary);
  } else skip('the F-16 design is certified', 'the compile result has no verification slot');
  if (r.gains || r.eps_regions || r.verification) await shot(page, '02-f16-design.png');
  if (r.derivation) {
    await tab(page, 'derivation');
    const rows = await page.locator('table.mat').first().locator('tbody tr').count();
    check('A** is shown with N + 1 = 5 rows', rows === 5, `${rows} rows`);
    await shot(page, '03-f16-derivation.png');
  } else skip('A** is shown', 'the compile result has no derivation slot');
  if (r.generated && r.generated.length) {
    await tab(page, 'code');
    check('the generated code is shown', ((await page.textContent('pre.rust')) || '').length > 100);
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('.codefile button')]);
    check('the generated code downloads', download.suggestedFilename().endsWith('.rs'), download.suggestedFilename());
    await shot(page, '04-f16-code.png');
  } else skip('the generated code is shown and downloads', 'the compile result has no generated slot');
  // The simulation view on real traces, with the paper's F-16 gains typed in (method.md
  // section 7): runs whether or not the synthesis is wired in.
  if (f16 && r.model && r.model.scenarios.length) {
    await tab(page, 'simulation');
    await page.fill('#gains', '4450, 2250, 0, -300');
    await page.evaluate(() => { window.robcPlayground.state.sim = null; });
    await page.click('#run');
    await page.waitForFunction(() => window.robcPlayground.state.sim !== null, null, { timeout: 120000 });
    const sim = await page.evaluate(() => window.robcPlayground.state.sim);
    const runsWanted = r.model.params.length ? 3 : 1; // f16: run CLa at min, nominal, max
    check('the F-16 scenario simulates with the paper\'s gains', sim.ok && sim.runs.length === runsWanted, sim.error || JSON.stringify(sim.diagnostics));
    const paths = await page.locator('svg.robc-plot path.trace').evaluateAll((ps) => ps.map((p) => (p.getAttribute('d') || '').length));
    const panels = await page.locator('svg.robc-plot').count();
    check('the simulation plots render (a panel per signal, a trace per run)', panels >= 4 && paths.length >= panels * runsWanted - runsWanted && paths.every((n) => n > 50), `${panels} panels, ${paths.length} traces`);
    check('the plot shows the reference dashed', (await page.locator('svg.robc-plot path.trace[stroke-dasharray="5 4"]').count()) >= 1);
    perf.simulate_ms = await page.evaluate(() => window.robcPlayground.state.timings.simulateMs);
    await shot(page, '05-f16-simulation-paper-gains.png');
    await page.fill('#gains', '');
  }
  const simPending = (r.pending_stages || []).includes('sim');
  if (r.model && r.model.scenarios.length && (!simPending || REQUIRE_FULL)) {
    await tab(page, 'simulation');
    await page.evaluate(() => { window.robcPlayground.state.sim = null; });
    await page.click('#run');
    await page.waitForFunction(() => window.robcPlayground.state.sim !== null, null, { timeout: 120000 });
    const sim = await page.evaluate(() => window.robcPlayground.state.sim);
    check('the simulation runs with the design\'s gains', sim.ok && sim.runs.length >= 1, sim.error || '');
    const paths = await page.locator('svg.robc-plot path.trace').evaluateAll((ps) => ps.map((p) => (p.getAttribute('d') || '').length));
    check('the simulation plot of the design renders', paths.length >= 1 && paths.every((n) => n > 50), `${paths.length} traces`);
    perf.simulate_ms = await page.evaluate(() => window.robcPlayground.state.timings.simulateMs);
    await shot(page, '05-f16-simulation-design.png');
  } else skip('the simulation plot of the design renders', simPending ? 'this build does not run the simulation' : 'no scenario');

  // ---- an error is shown at the right line ----------------------------------------------
  if (f16) {
    const lines = f16.source.split('\n');
    const at = lines.findIndex((l) => /^\s*model\b/.test(l));
    const expectedLine = at + 2; // the line inserted after `model ...`, 1-based
    await page.evaluate((lineNo) => {
      const { view } = window.robcPlayground;
      const pos = view.state.doc.line(lineNo).to;
      view.dispatch({ selection: { anchor: pos } });
      view.focus();
    }, at + 1);
    await page.keyboard.press('End');
    await page.keyboard.type('\nconst @@ = 1');
    await page.waitForFunction(() => { const s = window.robcPlayground.state; return s.editAt === null && s.compile && !s.compile.ok; }, null, { timeout: 30000 });
    await tab(page, 'problems');
    r = await compileResult(page);
    const first = r.diagnostics.find((d) => d.severity === 'error');
    const primary = first && first.labels.find((l) => l.primary);
    check('the introduced error is reported', !!first, r.rendered);
    check(`the error points at line ${expectedLine}`, !!primary && primary.start_pos.line === expectedLine, primary ? `line ${primary.start_pos.line}` : 'no primary label');
    check('the problems list shows it at that line', (await page.locator(`#view-problems .diag.error[data-line="${expectedLine}"]`).count()) >= 1);
    const inline = await page.evaluate(() => {
      const { view } = window.robcPlayground;
      const mark = document.querySelector('.cm-lintRange-error');
      return mark ? view.state.doc.lineAt(view.posAtDOM(mark)).number : null;
    });
    check('the editor underlines it inline at that line', inline === expectedLine, `underline at line ${inline}`);
    check('the lint gutter marks it', (await page.locator('.cm-lint-marker-error').count()) >= 1);
    check('the status shows the error count', (await page.textContent('#status')).includes('error'));
    await page.click(`#view-problems .diag.error[data-line="${expectedLine}"] button.code`);
    await page.waitForSelector('#view-problems .explain', { timeout: 10000 });
    check('the code button shows the long explanation', ((await page.textContent('#view-problems .explain')) || '').startsWith(first.code));
    await shot(page, '06-error.png');
  }

  // ---- edit-to-result latency for f16 ----------------------------------------------------
  if (f16) {
    await setSourceAndWait(page, f16.source);
    const samples = [];
    for (let i = 0; i < 15; i++) {
      samples.push(await page.evaluate(() => new Promise((resolve) => {
        const { view, state } = window.robcPlayground;
        const before = state.timings.history.length;
        const end = view.state.doc.length;
        view.dispatch({ changes: { from: end, insert: ' ' } }); // an edit the user could type
        const poll = () => (state.timings.history.length > before && state.editAt === null
          ? resolve({ ...state.timings.history[state.timings.history.length - 1] })
          : requestAnimationFrame(poll));
        poll();
      })));
    }
    perf.compile_ms_median = median(samples.map((s) => s.compileMs));
    perf.edit_to_result_ms_median = median(samples.map((s) => s.editToResultMs));
    perf.edit_to_result_ms_max = Math.max(...samples.map((s) => s.editToResultMs));
    perf.stages = (await compileResult(page)).stages;
    check('F-16 still compiles after the edits', (await compileResult(page)).ok);
  }

  // ---- the URL reproduces the source -----------------------------------------------------
  await page.waitForTimeout(400); // the URL is written 300 ms after the last edit
  const shared = await page.evaluate(() => location.href);
  const mine = await page.evaluate(() => window.robcPlayground.source());
  check('the URL carries the source (#s=...)', /#s=[A-Za-z0-9_-]+/.test(shared));
  const page2 = await openPage(shared);
  check('opening the link reproduces the source exactly', (await page2.evaluate(() => window.robcPlayground.source())) === mine);
  await page2.close();

  // ---- every example compiles in the browser, to the CLI's gains bit for bit -------------
  // Issue 12 item 4: the same spec gives the same gains from `robc compile --emit json` and
  // from the playground. The page's numbers are the worker's compile result (JSON.parse of
  // the wasm's shortest round-trip output, structured-cloned to the page), read as bits in
  // the page itself; one check per examples/*.rt.
  for (const file of [...new Set([...exampleFiles, ...examples.map((e) => e.file)])].sort()) {
    const ex = examples.find((e) => e.file === file);
    const same = `example ${file}: the playground's gains are those of robc compile --emit json, bit for bit`;
    if (!ex) {
      check(`example ${file} compiles without errors`, false, 'examples/ has it but the playground does not embed it (rebuild wasm/)');
      check(same, false, 'not in the playground');
      continue;
    }
    let res;
    try {
      const restarts = await page.evaluate(() => window.robcPlayground.client.restarts);
      await page.evaluate((t) => window.robcPlayground.setSource(t), ex.source);
      await page.waitForFunction(([t, n]) => {
        const { state, client } = window.robcPlayground;
        return (state.compiledSource === t && state.editAt === null) || client.restarts > n;
      }, [ex.source, restarts], { timeout: EXAMPLE_TIMEOUT_MS });
      const s = await page.evaluate(() => window.robcPlayground.state.compiledSource);
      if (s === ex.source) res = await compileResult(page);
      else throw new Error('the compiler worker was restarted (timed out or trapped) while compiling it');
    } catch (error) {
      check(`example ${file} compiles without errors`, false, String(error && error.message || error).split('\n')[0]);
      check(same, false, 'no compile result');
      continue;
    }
    const errors = res.diagnostics.filter((d) => d.severity === 'error');
    check(`example ${file} compiles without errors`, errors.length === 0, res.rendered);
    const cli = cliGains.get(file);
    const onDisk = exampleFiles.includes(file) ? fs.readFileSync(path.join(ROOT, 'examples', file), 'utf8') : null;
    if (!cli) check(same, false, `examples/${file} is not on disk (the playground embeds a stale copy: rebuild wasm/)`);
    else if (cli.error) check(same, false, cli.error);
    else if (onDisk !== ex.source) check(same, false, `the playground embeds a different examples/${file} than the one on disk (rebuild wasm/)`);
    else if (!res.gains && !REQUIRE_FULL) skip(same, 'the compile result has no gains slot');
    else {
      const mine = res.gains ? await page.evaluate(`(${f64Bits})(window.robcPlayground.state.compile.gains.values)`) : null;
      const want = f64Bits(cli.values);
      check(same, !!mine && mine.length === want.length && mine.every((b, i) => b === want[i]),
        `playground ${res.gains ? JSON.stringify(res.gains.values) : 'no gains'} [${mine ? mine.join(' ') : ''}], CLI ${JSON.stringify(cli.values)} [${want.join(' ')}]`);
    }
  }

  // ---- a panic is survived ---------------------------------------------------------------
  const reply = await page.evaluate(() => window.robcPlayground.client.request('panic'));
  check('a panic comes back as a message', !reply.ok && reply.fatal && String(reply.panic).includes('debug_panic'), JSON.stringify(reply));
  check('the page reports the panic', await page.isVisible('#banner'));
  const again = await page.evaluate(() => window.robcPlayground.client.request('compile', { source: window.robcPlayground.source() }));
  check('a fresh compiler instance answers after the panic', again.ok && again.result.robc_version.length > 0, JSON.stringify(again).slice(0, 400));

  check('no errors in the page console', pageErrors.length === 0, pageErrors.join(' | '));
} catch (error) {
  check('the browser test ran to the end', false, error && error.stack || String(error));
} finally {
  await context.close();
  server.close();
  fs.rmSync(profile, { recursive: true, force: true });
}

// ---- report ---------------------------------------------------------------------------
const kib = (b) => `${(b / 1024).toFixed(0)} KiB`;
console.log(`\n  .wasm size: ${kib(raw)} raw (target < 1.5 MB), ${kib(gz)} gzipped (target < 500 kB)`);
if (perf.edit_to_result_ms_median !== undefined) {
  console.log(`  f16 edit -> results: median ${perf.edit_to_result_ms_median.toFixed(1)} ms, max ${perf.edit_to_result_ms_max.toFixed(1)} ms (target < 100 ms); compile in the worker: median ${perf.compile_ms_median.toFixed(2)} ms; stages: ${perf.stages.join(', ')}`);
}
if (perf.simulate_ms !== undefined) console.log(`  f16 simulation (first scenario, all runs) in the worker: ${perf.simulate_ms.toFixed(0)} ms`);
fs.writeFileSync(path.join(DIST, 'performance.json'), `${JSON.stringify(perf, null, 2)}\n`);
if (process.env.ROBC_UPDATE_PERF === '1') updatePerformanceDoc(perf);
console.log(`\n${passed} passed, ${failed} failed, ${skipped} skipped`);
process.exit(failed ? 1 : 0);

function updatePerformanceDoc(p) {
  const file = path.join(ROOT, 'docs', 'performance.md');
  const begin = '<!-- playground:begin (written by ROBC_UPDATE_PERF=1 bash wasm/test.sh) -->';
  const end = '<!-- playground:end -->';
  const fmt = (v, d = 1) => (v === undefined ? 'not measured' : `${v.toFixed(d)} ms`);
  const section = [begin, '## Browser playground (wasm/)', '',
    `Measured by \`wasm/test.sh\` in headless Chromium (${new Date().toISOString().slice(0, 10)}, ${os.cpus().length} cores, load average ${os.loadavg()[0].toFixed(1)} while other builds ran); stages run in compile(): ${(p.stages || []).join(', ') || 'n/a'}. Timings scale with the load; the wasm build is opt-level \"z\".`, '',
    '| quantity | measured | target |', '| --- | --- | --- |',
    `| robc_wasm_bg.wasm, raw | ${(p.wasm_bytes / 1024).toFixed(0)} KiB | < 1.5 MB |`,
    `| robc_wasm_bg.wasm, gzip -9 | ${(p.wasm_gzip_bytes / 1024).toFixed(0)} KiB | < 500 kB |`,
    `| f16: edit to results shown (median of 15, incl. 25 ms debounce) | ${fmt(p.edit_to_result_ms_median)} | < 100 ms |`,
    `| f16: edit to results shown (max of 15) | ${fmt(p.edit_to_result_ms_max)} | |`,
    `| f16: compile() in the worker (median) | ${fmt(p.compile_ms_median, 2)} | |`,
    `| f16: simulate() first scenario | ${fmt(p.simulate_ms, 0)} | |`,
    `| page load to first result | ${p.load_to_first_result_ms} ms | |`, '', end].join('\n');
  let text = fs.existsSync(file) ? fs.readFileSync(file, 'utf8') : '# Performance\n';
  const i = text.indexOf(begin), j = text.indexOf(end);
  text = i >= 0 && j > i ? text.slice(0, i) + section + text.slice(j + end.length) : `${text.trimEnd()}\n\n${section}\n`;
  fs.mkdirSync(path.dirname(file), { recursive: true });
  fs.writeFileSync(file, text);
  console.log(`  wrote ${path.relative(ROOT, file)}`);
}
