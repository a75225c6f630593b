// The VS Code client: starts `robc lsp` for .rt files (the binary from the `robc.path`
// setting, `robc` on PATH by default). Highlighting comes from syntaxes/robc.tmLanguage.json;
// everything else (diagnostics, hover, definitions, references, completion, outline,
// semantic tokens, formatting) from the server.
const vscode = require('vscode');
const { LanguageClient } = require('vscode-languageclient/node');

let client;

function activate(context) {
  const command = vscode.workspace.getConfiguration('robc').get('path') || 'robc';
  const server = { command, args: ['lsp'] };
  client = new LanguageClient(
    'robc',
    'robc language server',
    { run: server, debug: server },
    { documentSelector: [{ scheme: 'file', language: 'robc' }, { scheme: 'untitled', language: 'robc' }] },
  );
  context.subscriptions.push({ dispose: () => client && client.stop() });
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
