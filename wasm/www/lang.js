// Syntax highlighting for .rt specs: a CodeMirror stream tokenizer (the grammar is small and
// line-oriented, so a stream language is exact enough and costs no parser build step).
import { StreamLanguage, HighlightStyle } from '@codemirror/language';
import { tags as t } from '@lezer/highlight';

const KEYWORDS = new Set([
  'model', 'const', 'uncertain', 'in', 'nominal', 'state', 'input', 'output', 'disturbance',
  'let', 'der', 'operating', 'point', 'design', 'track', 'order', 'epsilon', 'fraction',
  'optimise', 'optimize', 'core', 'degree', 'gain', 'bound', 'scenario', 'duration', 'step', 'reference',
  'fault', 'efficiency', 'during', 'limit', 'rate', 'run', 'at', 'min', 'max', 'grid',
  'integrator', 'A', 'b', 'c', 'T',
]);
// After these keywords the next name is being declared.
const DECLARES = new Set(['model', 'const', 'uncertain', 'state', 'input', 'output', 'disturbance', 'let', 'der', 'scenario']);
const FUNCTIONS = new Set([
  'sin', 'cos', 'tan', 'exp', 'log', 'sqrt', 'abs', 'atan', 'atan2', 'tanh',
  'ramp', 'poly', 'one_minus_cosine', 'sine', 'table', 'dryden',
]);
const UNITS = new Set(['deg', 's', 'ms', 'Hz', 'rad']);

export const robcLanguage = StreamLanguage.define({
  name: 'robc',
  startState: () => ({ declare: false }),
  token(stream, state) {
    if (stream.eatSpace()) return null;
    if (stream.match('//')) { stream.skipToEnd(); return 'comment'; }
    if (stream.match(/^"(?:[^"\\]|\\.)*"?/)) return 'string';
    if (stream.match(/^(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?/)) return 'number';
    if (stream.match(/^[A-Za-z_][A-Za-z0-9_]*/)) {
      const word = stream.current();
      if (state.declare) { state.declare = false; return 'def'; }
      if (DECLARES.has(word)) { state.declare = true; return 'keyword'; }
      if (word === 'step' && stream.peek() === '(') return 'builtin';
      if (FUNCTIONS.has(word) && stream.peek() === '(') return 'builtin';
      if (KEYWORDS.has(word)) return 'keyword';
      if (UNITS.has(word)) return 'atom';
      return 'variable';
    }
    state.declare = false;
    if (stream.match(/^[+\-*/^=]/)) return 'operator';
    if (stream.match(/^[[\](){}]/)) return 'bracket';
    stream.next();
    return null;
  },
  languageData: { commentTokens: { line: '//' } },
});

export const robcHighlight = HighlightStyle.define([
  { tag: t.keyword, color: '#7c3aed', fontWeight: '600' },
  { tag: t.comment, color: '#6b7280', fontStyle: 'italic' },
  { tag: t.string, color: '#0f766e' },
  { tag: t.number, color: '#b45309' },
  { tag: t.definition(t.variableName), color: '#1d4ed8', fontWeight: '600' },
  { tag: t.standard(t.variableName), color: '#0369a1' },
  { tag: t.atom, color: '#be185d' },
  { tag: t.operator, color: '#475569' },
  { tag: t.bracket, color: '#64748b' },
]);
