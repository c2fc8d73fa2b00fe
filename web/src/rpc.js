// The one request/response protocol between the page and WebEyeTrack's Web Workers.
//
//   // page                                        // worker
//   const rpc = createRpc(worker, { name: 'tracker' });   serveRpc(self, {
//   const r = await rpc.call('frame', { t, bitmap }, [bitmap]);   frame: (f) => withTransfer(result, [buf]),
//   rpc.close();   // rejects what is pending, ends the worker    });
//
// Envelope (structured-clone messages, nothing else on the wire):
//   request   {rpc: 1, id, type, fields}
//   response  {rpc: 1, id, ok: true, result} | {rpc: 1, id, ok: false, error: {name, message}}
// `fields` and `result` are plain cloneable objects; transferables go in the transfer lists.
// Messages without `rpc: 1` are ignored on both sides, so a worker may carry other traffic.
//
// Failure: a handler's throw (or rejection) rejects that call only, with an Error of the same
// name and message. A worker that fails (an 'error' event: the script did not load, an uncaught
// exception outside a handler; or a 'messageerror') rejects every pending call, and every later
// call, with one Error saying which worker failed and why.

export const RPC_VERSION = 1;

/**
 * @typedef {Object} RpcClient
 * @property {(type: string, fields?: Object, transfer?: Transferable[]) => Promise<any>} call
 *   send one request; resolves with the handler's result, rejects with its error
 * @property {(reason?: Error) => void} close  reject every pending call, stop listening, terminate the worker
 * @property {number} pending  requests sent and not yet answered
 * @property {Error | null} failure  why the worker is unusable (worker failure or close), else null
 */

/**
 * Rebuild an Error from its wire form.
 * @param {{name?: string, message?: string} | string | undefined} e
 */
function toError(e) {
  if (typeof e === 'string') return new Error(e);
  const err = new Error(e?.message ?? 'unknown error');
  if (e?.name && e.name !== 'Error') err.name = e.name;
  return err;
}

/**
 * The client side of the protocol, over a Worker (or anything with postMessage/addEventListener,
 * such as a MessagePort).
 * @param {Worker | MessagePort | any} worker
 * @param {{name?: string}} [options]  name: used in failure messages ('tracker' -> "tracker worker failed: ...")
 * @returns {RpcClient}
 */
export function createRpc(worker, { name = 'worker' } = {}) {
  let next = 1;
  /** @type {Map<number, {resolve: (v: any) => void, reject: (e: Error) => void}>} */
  const pending = new Map();
  /** @type {Error | null} */
  let failure = null;

  const onMessage = (ev) => {
    const m = ev.data;
    if (!m || m.rpc !== RPC_VERSION) return;
    const p = pending.get(m.id);
    if (!p) return;
    pending.delete(m.id);
    if (m.ok) p.resolve(m.result);
    else p.reject(toError(m.error));
  };
  const failAll = (err) => {
    if (!failure) failure = err;
    for (const p of pending.values()) p.reject(err);
    pending.clear();
  };
  const onError = (ev) => {
    ev?.preventDefault?.();
    const why = ev?.message || ev?.error?.message || 'could not start (check its URL) or crashed';
    failAll(new Error(`${name} worker failed: ${why}`));
    detach();
  };
  const onMessageError = () => {
    failAll(new Error(`${name} worker failed: a message could not be deserialised`));
    detach();
  };
  const detach = () => {
    worker.removeEventListener?.('message', onMessage);
    worker.removeEventListener?.('error', onError);
    worker.removeEventListener?.('messageerror', onMessageError);
  };
  worker.addEventListener('message', onMessage);
  worker.addEventListener('error', onError);
  worker.addEventListener('messageerror', onMessageError);
  worker.start?.(); // MessagePort: addEventListener does not start it

  return {
    call(type, fields = {}, transfer = []) {
      if (failure) return Promise.reject(failure);
      const id = next++;
      return new Promise((resolve, reject) => {
        pending.set(id, { resolve, reject });
        try {
          worker.postMessage({ rpc: RPC_VERSION, id, type, fields }, transfer);
        } catch (err) {
          pending.delete(id);
          reject(err);
        }
      });
    },
    close(reason = new Error(`${name} worker closed`)) {
      failAll(reason);
      detach();
      worker.terminate?.();
    },
    get pending() {
      return pending.size;
    },
    get failure() {
      return failure;
    },
  };
}

const TRANSFER = Symbol('rpc.transfer');

/**
 * A handler's result with the buffers to transfer (not copy) back to the page.
 * @template T
 * @param {T} value
 * @param {Transferable[]} transfer
 * @returns {{value: T, [TRANSFER]: Transferable[]}}
 */
export function withTransfer(value, transfer) {
  return { value, [TRANSFER]: transfer };
}

/**
 * @callback RpcHandler
 * @param {Object} fields  the request's fields
 * @returns {any | Promise<any>}  the result (cloneable), or withTransfer(result, transfer)
 */

/**
 * The worker side of the protocol: answer each request with its handler. Requests are handled as
 * they arrive (an async handler does not block the next request).
 * @param {DedicatedWorkerGlobalScope | MessagePort | any} scope  `self` in a worker
 * @param {Record<string, RpcHandler>} handlers  request type -> handler
 * @returns {() => void}  stop serving
 */
export function serveRpc(scope, handlers) {
  const reply = (m, transfer = []) => {
    try {
      scope.postMessage(m, transfer);
    } catch (err) {
      // e.g. DataCloneError: the result cannot be cloned; answer with the error instead
      scope.postMessage({ rpc: RPC_VERSION, id: m.id, ok: false, error: { name: err?.name ?? 'Error', message: String(err?.message ?? err) } });
    }
  };
  const onMessage = async (ev) => {
    const m = ev.data;
    if (!m || m.rpc !== RPC_VERSION || m.ok !== undefined) return;
    try {
      const h = Object.hasOwn(handlers, m.type) ? handlers[m.type] : null;
      if (!h) throw new Error(`unknown request '${m.type}' (known: ${Object.keys(handlers).join(', ')})`);
      const out = await h(m.fields ?? {});
      if (out && typeof out === 'object' && TRANSFER in out) reply({ rpc: RPC_VERSION, id: m.id, ok: true, result: out.value ?? null }, out[TRANSFER]);
      else reply({ rpc: RPC_VERSION, id: m.id, ok: true, result: out ?? null });
    } catch (err) {
      reply({ rpc: RPC_VERSION, id: m.id, ok: false, error: { name: err?.name ?? 'Error', message: String(err?.message ?? err) } });
    }
  };
  scope.addEventListener('message', onMessage);
  scope.start?.();
  return () => scope.removeEventListener('message', onMessage);
}
