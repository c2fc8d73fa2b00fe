// Loss-free upload queue for gaze samples, markers and fixations.
//
// Samples, markers and fixations are buffered in memory for at most `batchMs`, then sealed into a batch with
// the next sequence number (0, 1, 2, ...) and written to durable storage (IndexedDB in the browser)
// BEFORE any attempt to send it. A single sender posts the oldest stored batch until the server
// acknowledges it (2xx; a retry of a batch the server already has is acknowledged as a duplicate),
// then deletes it. Network errors, 5xx and 429 are retried with exponential backoff and jitter
// (honouring Retry-After); a reload or crash resumes from storage with the same numbering. The
// server stores each (session, seq) exactly once, so nothing is lost and nothing is duplicated.
//
// Only gaze numbers and markers are queued; never images or video.

/**
 * @typedef {{t_ms: number, x: number|null, y: number|null, state?: 'ok'|'blink'|'noFace'|'uncalibrated',
 *   fixation_id?: number|null, confidence?: number|null, distance_cm?: number|null,
 *   head_yaw_deg?: number|null, head_pitch_deg?: number|null, head_roll_deg?: number|null,
 *   head_x_cm?: number|null, head_y_cm?: number|null, head_z_cm?: number|null}} GazeSample
 *   t_ms: ms since the session started; x, y: normalised screen coords (centre 0, +x right, +y down);
 *   state: the tracker's GazeSample.state; head pose: Euler angles (deg), face origin (camera frame, cm).
 * @typedef {{t_ms: number, kind: string, stimulus_id?: number|null, label?: string}} Marker
 * @typedef {{fixation_id: number, onset_ms: number, duration_ms: number, x: number, y: number, n_samples?: number}} Fixation
 * @typedef {{seq: number, samples: GazeSample[], markers: Marker[], fixations?: Fixation[]}} Batch
 * @typedef {{ok: boolean, status: number, retryAfterMs?: number}} SendResult
 */

/** Outcome classes of one send attempt. */
export function classify(status) {
  if (status >= 200 && status < 300) return 'ack';
  if (status === 0 || status === 408 || status === 429 || status >= 500) return 'retry';
  return 'reject'; // 4xx: retrying cannot help (bad token, invalid batch, conflicting seq)
}

/** 4xx answers after which a batch is dropped (counted as rejected): retrying can never succeed. */
export const DROP_STATUSES = new Set([409, 413, 422]);

/** Exponential backoff with jitter: base * 2^attempt, capped, times a factor in [0.5, 1.5). */
export function backoffMs(attempt, baseMs = 250, maxMs = 30000, random = Math.random) {
  return Math.min(maxMs, baseMs * 2 ** attempt) * (0.5 + random());
}

/** In-memory store with the same interface as IndexedDBStore (tests, or no IndexedDB). */
export class MemoryStore {
  constructor() { this.batches = new Map(); this.meta = new Map(); }
  async getMeta(session) { return this.meta.get(session) ?? null; }
  async setMeta(session, meta) { this.meta.set(session, { ...meta }); }
  /** Write the batch and the new meta together (atomically in IndexedDB). */
  async putBatch(session, batch, meta) {
    this.batches.set(`${session}\u0000${batch.seq}`, structuredClone(batch));
    this.meta.set(session, { ...meta });
  }
  async deleteBatch(session, seq) { this.batches.delete(`${session}\u0000${seq}`); }
  async listBatches(session) {
    return [...this.batches.entries()].filter(([k]) => k.startsWith(`${session}\u0000`))
      .map(([, b]) => structuredClone(b)).sort((a, b) => a.seq - b.seq);
  }
  async firstBatch(session) { return (await this.listBatches(session))[0] ?? null; }
  async countBatches(session) { return (await this.listBatches(session)).length; }
}

/**
 * Open (creating at version 1 with `upgrade(db)`) the IndexedDB database `name`: shared by the
 * batch store here and the recording store (recording_core.js).
 * @param {IDBFactory | undefined} idb @param {string} name @param {(db: IDBDatabase) => void} upgrade
 * @returns {Promise<IDBDatabase>}
 */
export function openIdb(idb, name, upgrade) {
  if (!idb) return Promise.reject(new Error('IndexedDB is not available in this browser'));
  return new Promise((resolve, reject) => {
    const req = idb.open(name, 1);
    req.onupgradeneeded = () => upgrade(req.result);
    req.onsuccess = () => resolve(req.result);
    req.onerror = () => reject(req.error);
  });
}

/**
 * One durable transaction: `fn(tx, done)` issues the requests, `done(result)` sets what the promise
 * resolves to once the transaction has committed.
 * @param {IDBDatabase} db @param {string[]} stores @param {IDBTransactionMode} mode
 * @param {(tx: IDBTransaction, done: (r: any) => void) => void} fn
 */
export function idbTx(db, stores, mode, fn) {
  return new Promise((resolve, reject) => {
    const tx = db.transaction(stores, mode, { durability: 'strict' });
    let result;
    tx.oncomplete = () => resolve(result);
    tx.onerror = () => reject(tx.error);
    tx.onabort = () => reject(tx.error ?? new Error('IndexedDB transaction aborted'));
    fn(tx, (r) => { result = r; });
  });
}

/** Every key [id, n] of one session / recording (n = 0, 1, 2, ...). */
export function idKeyRange(id) { return IDBKeyRange.bound([id, 0], [id, Number.MAX_SAFE_INTEGER]); }

/** Durable store in IndexedDB: object stores `batches` (key [session, seq]) and `meta` (key session). */
export class IndexedDBStore {
  constructor(name = 'webeyetrack-uploads', indexedDB = globalThis.indexedDB) {
    this.name = name;
    this.idb = indexedDB;
    this._db = null;
  }
  async open() {
    this._db ??= await openIdb(this.idb, this.name, (db) => {
      db.createObjectStore('batches', { keyPath: ['session', 'seq'] });
      db.createObjectStore('meta', { keyPath: 'session' });
    });
    return this._db;
  }
  async _tx(stores, mode, fn) { return idbTx(await this.open(), stores, mode, fn); }
  async getMeta(session) {
    return this._tx(['meta'], 'readonly', (tx, done) => {
      const req = tx.objectStore('meta').get(session);
      req.onsuccess = () => done(req.result ? { ...req.result, session: undefined } : null);
    });
  }
  async setMeta(session, meta) {
    return this._tx(['meta'], 'readwrite', (tx) => tx.objectStore('meta').put({ ...meta, session }));
  }
  async putBatch(session, batch, meta) {
    return this._tx(['batches', 'meta'], 'readwrite', (tx) => {
      tx.objectStore('batches').put({ session, ...batch });
      tx.objectStore('meta').put({ ...meta, session });
    });
  }
  async deleteBatch(session, seq) {
    return this._tx(['batches'], 'readwrite', (tx) => tx.objectStore('batches').delete([session, seq]));
  }
  async listBatches(session) {
    return this._tx(['batches'], 'readonly', (tx, done) => {
      const req = tx.objectStore('batches').getAll(idKeyRange(session));
      req.onsuccess = () => done(req.result.map(({ session: _s, ...b }) => b).sort((a, b) => a.seq - b.seq));
    });
  }
  /** The oldest stored batch only (keys [session, seq] sort by seq): the sender reads one batch
   * per send, so a long outage's backlog is not read back whole for every acknowledgement. */
  async firstBatch(session) {
    return this._tx(['batches'], 'readonly', (tx, done) => {
      const req = tx.objectStore('batches').getAll(idKeyRange(session), 1);
      req.onsuccess = () => done(req.result.length ? (({ session: _s, ...b }) => b)(req.result[0]) : null);
    });
  }
  async countBatches(session) {
    return this._tx(['batches'], 'readonly', (tx, done) => {
      const req = tx.objectStore('batches').count(idKeyRange(session));
      req.onsuccess = () => done(req.result);
    });
  }
}

/**
 * A sender that POSTs a batch to the study server with the session token.
 * @param {string} url e.g. '/api/participant/session/batches'
 * @param {string} token the session token (wet_s_...)
 * @returns {(batch: Batch) => Promise<SendResult>}
 */
export function httpSender(url, token, fetchImpl = globalThis.fetch) {
  return async (batch) => {
    try {
      const r = await fetchImpl(url, {
        method: 'POST', keepalive: JSON.stringify(batch).length < 60000,
        headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${token}` },
        body: JSON.stringify(batch),
      });
      const ra = Number(r.headers.get('Retry-After'));
      return { ok: r.ok, status: r.status, retryAfterMs: Number.isFinite(ra) && ra > 0 ? ra * 1000 : undefined };
    } catch {
      return { ok: false, status: 0 }; // network error, server down
    }
  };
}

export class UploadQueue {
  /**
   * @param {object} o
   * @param {string} o.session key of this session in the store (e.g. a hash of the token)
   * @param {(batch: Batch) => Promise<SendResult>} o.send
   * @param {MemoryStore|IndexedDBStore} [o.store]
   * @param {number} [o.batchMs=1000] seal the buffer at least this often (ms)
   * @param {number} [o.maxSamples=300] ...or when it holds this many samples (server limit 1000)
   * @param {number} [o.baseMs=250] first retry delay (ms)
   * @param {number} [o.maxBackoffMs=30000]
   * @param {(state: object) => void} [o.onState] progress callback {pending, acked, retries, rejected, lastError}
   * @param {{setTimeout: Function, clearTimeout: Function}} [o.timers]
   */
  constructor({ session, send, store = new MemoryStore(), batchMs = 1000, maxSamples = 300, baseMs = 250,
    maxBackoffMs = 30000, onState = () => {}, timers = globalThis, random = Math.random }) {
    if (!session) throw new Error('UploadQueue needs a session key');
    Object.assign(this, { session, send, store, batchMs, maxSamples, baseMs, maxBackoffMs, onState, timers, random });
    this.samples = [];
    this.markers = [];
    this.fixations = [];
    this.meta = null;
    this.stats = { acked: 0, duplicates: 0, retries: 0, rejected: 0, lastError: null };
    this._pending = 0;
    this._running = false;
    this._wake = null;
    this._wakeSleep = null;
    this.halted = false;
    this._sealTimer = null;
    this._sealing = Promise.resolve();
    this._idleWaiters = [];
  }

  /** Load the sequence counter and any batches left over from a previous page load. */
  async init() {
    this.meta = (await this.store.getMeta(this.session)) ?? { nextSeq: 0 };
    this._pending = await this.store.countBatches(this.session);
    return this;
  }

  addSample(s) {
    this.samples.push(s);
    if (this.samples.length >= this.maxSamples) this.seal();
  }

  addMarker(m) { this.markers.push(m); }

  addFixation(f) { this.fixations.push(f); }

  /** Close the in-memory buffer into a numbered batch, store it durably, wake the sender. */
  seal() {
    // Take the buffer and the number now (synchronously), so batches are numbered in order and
    // samples added while the write is in progress go to the next batch.
    if (this.samples.length || this.markers.length || this.fixations.length) {
      const batch = { seq: this.meta.nextSeq, samples: this.samples, markers: this.markers };
      if (this.fixations.length) batch.fixations = this.fixations;
      this.samples = [];
      this.markers = [];
      this.fixations = [];
      this.meta = { ...this.meta, nextSeq: batch.seq + 1 };
      const meta = this.meta;
      this._sealing = this._sealing.then(async () => {
        await this.store.putBatch(this.session, batch, meta);
        this._pending += 1;
        this._emit();
        this._kick();
      });
    }
    return this._sealing;
  }

  /** Start sealing every batchMs and sending. */
  start() {
    if (this._running) return;
    this._running = true;
    this.halted = false;
    const tick = () => {
      this.seal();
      this._sealTimer = this.timers.setTimeout(tick, this.batchMs);
    };
    this._sealTimer = this.timers.setTimeout(tick, this.batchMs);
    this._loop = this._sendLoop();
  }

  /** Stop timers and the sender; stored batches stay for the next start(). */
  async stop() {
    this._running = false;
    this.timers.clearTimeout(this._sealTimer);
    this._kick();
    if (this._wakeSleep) this._wakeSleep();
    await this._loop;
  }

  get pending() { return this._pending; }

  /** Seal what is buffered and wait until everything stored is acknowledged (or timeout). */
  async flush(timeoutMs = 30000) {
    await this.seal();
    if (this._pending === 0) return true;
    return new Promise((resolve) => {
      const t = setTimeout(() => resolve(false), timeoutMs); // a wall-clock deadline, not a queue timer
      this._idleWaiters.push(() => { clearTimeout(t); resolve(true); });
      this._kick();
    });
  }

  _emit() { this.onState({ pending: this._pending, ...this.stats }); }

  /** Wake the sender if it waits for work (a backoff wait is not cut short). */
  _kick() {
    if (this._wake) { const w = this._wake; this._wake = null; w(); }
  }

  _sleep(ms) {
    return new Promise((resolve) => {
      const t = this.timers.setTimeout(() => { this._wakeSleep = null; resolve(); }, ms);
      this._wakeSleep = () => { this.timers.clearTimeout(t); resolve(); };
    });
  }

  async _sendLoop() {
    let attempt = 0;
    while (this._running) {
      const batch = await this.store.firstBatch(this.session);
      if (!batch) {
        this._pending = 0;
        this._idleWaiters.splice(0).forEach((f) => f());
        await new Promise((resolve) => { this._wake = resolve; });
        continue;
      }
      const r = await this.send(batch);
      const verdict = r.ok ? 'ack' : classify(r.status);
      if (verdict === 'retry') {
        this.stats.retries += 1;
        this.stats.lastError = `HTTP ${r.status || 'network error'}`;
        this._emit();
        await this._sleep(r.retryAfterMs ?? backoffMs(attempt, this.baseMs, this.maxBackoffMs, this.random));
        attempt += 1;
        continue;
      }
      attempt = 0;
      if (verdict === 'ack') {
        this.stats.acked += 1;
        if (this.stats.lastError?.startsWith('HTTP ')) this.stats.lastError = null; // a transient error is over
      }
      else if (DROP_STATUSES.has(r.status)) {
        // the server will never accept this batch (invalid, too large, or seq taken by other content)
        this.stats.rejected += 1;
        this.stats.lastError = `batch ${batch.seq} rejected: HTTP ${r.status}`;
      } else {
        // 401/403/404...: the session is not accepted; keep everything stored and stop
        this.stats.lastError = `uploads refused: HTTP ${r.status}; ${this._pending} batch(es) kept`;
        this._running = false;
        this.halted = true;
        this._emit();
        break;
      }
      await this.store.deleteBatch(this.session, batch.seq);
      this._pending = Math.max(0, this._pending - 1);
      this._emit();
    }
  }
}
