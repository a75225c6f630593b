// Tokenises every examples/*.rt with robc's TextMate grammar in a real TextMate engine
// (vscode-textmate on vscode-oniguruma, what VS Code runs) and compares the tokens with the
// reviewed snapshot editors/tests/textmate.snap (ROBC_UPDATE_SNAPSHOTS=1 rewrites it). It
// also runs the playground's reader of the same grammar (wasm/www/tmgrammar.mjs) on every
// line and requires the very same tokens, so the playground and VS Code never disagree.
// Run by editors/test.sh (which installs the packages); exits 1 on any difference.
import { readFileSync, readdirSync, writeFileSync, existsSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { compile } from '../../wasm/www/tmgrammar.mjs';

const require = createRequire(import.meta.url);
const vsctm = require('vscode-textmate');
const oniguruma = require('vscode-oniguruma');

const here = dirname(fileURLToPath(import.meta.url));
const root = join(here, '..', '..');
const grammarPath = join(root, 'editors', 'vscode', 'syntaxes', 'robc.tmLanguage.json');
const snapPath = join(here, 'textmate.snap');
const grammarText = readFileSync(grammarPath, 'utf8');

const wasm = readFileSync(require.resolve('vscode-oniguruma/release/onig.wasm'));
await oniguruma.loadWASM(wasm.buffer.slice(wasm.byteOffset, wasm.byteOffset + wasm.byteLength));
const registry = new vsctm.Registry({
  onigLib: Promise.resolve({
    createOnigScanner: (patterns) => new oniguruma.OnigScanner(patterns),
    createOnigString: (s) => new oniguruma.OnigString(s),
  }),
  loadGrammar: async (scope) =>
    scope === 'source.rt' ? vsctm.parseRawGrammar(grammarText, grammarPath) : null,
});
const engine = await registry.loadGrammar('source.rt');
const playground = compile(JSON.parse(grammarText));

// Adjacent tokens with the same scopes are one token (engines may cut them differently).
function merged(tokens) {
  const out = [];
  for (const t of tokens) {
    const last = out[out.length - 1];
    if (last && last.end === t.start && last.scopes.join(' ') === t.scopes.join(' ')) {
      last.end = t.end;
    } else {
      out.push({ ...t });
    }
  }
  return out;
}

const failures = [];
const snapshot = [];
const files = readdirSync(join(root, 'examples')).filter((f) => f.endsWith('.rt')).sort();
if (files.length < 5) failures.push(`expected at least five examples, found ${files.length}`);
for (const file of files) {
  snapshot.push(`== examples/${file}`);
  const lines = readFileSync(join(root, 'examples', file), 'utf8').split('\n');
  let stack = vsctm.INITIAL;
  lines.forEach((line, k) => {
    const r = engine.tokenizeLine(line, stack);
    stack = r.ruleStack;
    const real = merged(
      r.tokens.map((t) => ({
        start: t.startIndex,
        end: Math.min(t.endIndex, line.length),
        scopes: t.scopes.slice(1),
      })).filter((t) => t.end > t.start),
    );
    const ours = merged(playground(line));
    const show = (ts) =>
      ts
        .filter((t) => t.scopes.length > 0)
        .map((t) => `${line.slice(t.start, t.end)} <${t.scopes[t.scopes.length - 1]}>`)
        .join('  ');
    if (JSON.stringify(real) !== JSON.stringify(ours)) {
      failures.push(
        `examples/${file}:${k + 1}: the playground's tokens differ from vscode-textmate's\n` +
          `  vscode-textmate: ${show(real)}\n  playground:      ${show(ours)}`,
      );
    }
    const words = show(real);
    if (words) snapshot.push(`${k + 1}: ${words}`);
  });
}
const text = snapshot.join('\n') + '\n';
if (process.env.ROBC_UPDATE_SNAPSHOTS) writeFileSync(snapPath, text);
const want = existsSync(snapPath) ? readFileSync(snapPath, 'utf8') : '';
if (text !== want) {
  const a = want.split('\n');
  const b = text.split('\n');
  const first = b.findIndex((l, i) => l !== a[i]);
  failures.push(
    `the tokens differ from the reviewed snapshot ${snapPath} (first at its line ${first + 1}):\n` +
      `  snapshot: ${a[first] ?? '(end)'}\n  now:      ${b[first] ?? '(end)'}\n` +
      '  review the change, then ROBC_UPDATE_SNAPSHOTS=1 bash editors/test.sh',
  );
}
if (failures.length) {
  console.error(failures.join('\n'));
  process.exit(1);
}
console.log(`textmate: ${files.length} examples tokenised by vscode-textmate, as the snapshot and the playground's reader`);
