// The page's side of the worker: requests with ids, a timeout, and recovery. When the
// instance traps (a Rust panic) or a request runs too long, the worker is terminated and a
// fresh one (a new WebAssembly instance) takes its place; the caller gets an error value.
export class RobcClient {
  constructor({ timeoutMs = 30000, onRestart = () => {} } = {}) {
    this.timeoutMs = timeoutMs;
    this.onRestart = onRestart;
    this.nextId = 1;
    this.restarts = 0;
    this.spawn();
  }

  spawn() {
    this.pending = new Map();
    this.worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
    this.worker.onmessage = (event) => this.settle(event.data);
    this.worker.onerror = (event) => this.restart({ error: `the compiler worker failed to start: ${event.message || 'unknown error'}` });
  }

  settle(reply) {
    const entry = this.pending.get(reply.id);
    if (!entry) return;
    this.pending.delete(reply.id);
    clearTimeout(entry.timer);
    entry.resolve(reply);
    if (reply.fatal) this.restart(null, reply);
  }

  /** Replaces the worker; every request still waiting resolves with `failure`. */
  restart(failure, cause = failure) {
    this.worker.terminate();
    const waiting = [...this.pending.values()];
    this.restarts += 1;
    this.spawn();
    for (const entry of waiting) { clearTimeout(entry.timer); entry.resolve({ ok: false, fatal: true, ...(failure || { error: 'the compiler was restarted' }) }); }
    this.onRestart(cause);
  }

  /** Resolves with the worker's reply: {ok, result, ms} or {ok: false, error, panic, fatal}. */
  request(kind, data = {}) {
    const id = this.nextId++;
    return new Promise((resolve) => {
      const timer = setTimeout(() => {
        this.pending.delete(id);
        resolve({ ok: false, fatal: true, error: `${kind} took longer than ${this.timeoutMs / 1000} s and was stopped` });
        this.restart(null, { error: `${kind} timed out` });
      }, this.timeoutMs);
      this.pending.set(id, { resolve, timer });
      this.worker.postMessage({ id, kind, ...data });
    });
  }
}
