// Syntax highlighting for .rt specs with robc's TextMate grammar, the same file VS Code
// uses (editors/vscode/syntaxes/robc.tmLanguage.json, generated from the parser's grammar
// by tests/editor_grammar.rs), read by tmgrammar.mjs; this file only maps its scopes to
// CodeMirror styles.
import { StreamLanguage, HighlightStyle } from '@codemirror/language';
import { tags as t } from '@lezer/highlight';
import grammar from '../../editors/vscode/syntaxes/robc.tmLanguage.json';
import { compile } from './tmgrammar.mjs';

const tokenizeLine = compile(grammar);

// The CodeMirror style of a token: by its innermost scope's leading words.
const STYLES = [
  ['comment', 'comment'],
  ['string', 'string'],
  ['constant.numeric', 'number'],
  ['keyword.other.unit', 'atom'],
  ['entity.name.type.unit', 'atom'],
  ['constant.language', 'atom'],
  ['entity.name', 'def'],
  ['support.function', 'builtin'],
  ['variable.other.matrix', 'keyword'],
  ['keyword.operator', 'operator'],
  ['keyword', 'keyword'],
  ['punctuation.bracket', 'bracket'],
  ['variable', 'variable'],
];

export function styleOf(scopes) {
  const inner = scopes[scopes.length - 1];
  if (!inner) return null;
  const hit = STYLES.find(([prefix]) => inner === prefix || inner.startsWith(prefix + '.'));
  return hit ? hit[1] : null;
}

// Lines are tokenised whole (the grammar is line-based) and the stream walks the tokens.
let cachedLine = null;
let cachedTokens = [];

export const robcLanguage = StreamLanguage.define({
  name: 'robc',
  startState: () => ({}),
  token(stream) {
    if (stream.string !== cachedLine) {
      cachedLine = stream.string;
      cachedTokens = tokenizeLine(cachedLine);
    }
    const tok = cachedTokens.find((k) => k.end > stream.pos);
    if (!tok) {
      stream.skipToEnd();
      return null;
    }
    if (tok.start > stream.pos) {
      stream.pos = tok.start;
      return null;
    }
    stream.pos = tok.end;
    return styleOf(tok.scopes);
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
