// robc playground worker: owns the WebAssembly instance so that compiling never blocks the
// page. One request at a time; the page keeps only the latest compile request queued.
// A Rust panic traps (panic = "abort"); the trap is reported as `fatal` and the page
// replaces this worker with a fresh one (a trapped instance is not reused).
import init, * as robc from './pkg/robc_wasm.js';

const ready = init({ module_or_path: new URL('./pkg/robc_wasm_bg.wasm', import.meta.url) });

self.onmessage = async (event) => {
  const { id, kind } = event.data;
  try {
    await ready;
    const t0 = performance.now();
    let json;
    switch (kind) {
      case 'compile': json = robc.compile(event.data.source); break;
      case 'simulate':
        json = event.data.gains
          ? robc.simulate_with_gains(event.data.source, event.data.scenario || '', Float64Array.from(event.data.gains))
          : robc.simulate(event.data.source, event.data.scenario || '');
        break;
      case 'examples': json = robc.examples(); break;
      case 'explain': json = JSON.stringify(robc.explain(event.data.code)); break;
      case 'version': json = JSON.stringify(robc.version()); break;
      case 'panic': robc.debug_panic(); json = 'null'; break;
      default: throw new Error(`unknown request ${kind}`);
    }
    const ms = performance.now() - t0;
    self.postMessage({ id, kind, ok: true, result: JSON.parse(json), ms, bytes: json.length });
  } catch (error) {
    const fatal = error instanceof WebAssembly.RuntimeError;
    const panic = globalThis.__robcLastPanic || null;
    globalThis.__robcLastPanic = undefined;
    self.postMessage({ id, kind, ok: false, fatal, panic, error: String(error && error.message || error) });
  }
};
