// Personalised gaze heads in IndexedDB, keyed per user, device and model, so that a reload does
// not mean recalibrating. Works on the main thread and in workers (wherever `indexedDB` exists).
//
// Database 'webeyetrack', object store 'calibrations', key `${userId}|${deviceId}|${modelId}`;
// a record is {key, savedAt (ISO time), modelId, weights: [{name, shape, data: Float32Array}], meta}.

export const DB_NAME = 'webeyetrack';
export const STORE = 'calibrations';

/**
 * Identity of a model's head: its card name plus weight names and shapes (a head saved for one
 * model is never restored into another).
 * @param {{name: string}} card @param {{name: string, shape: number[]}[]} weights
 */
export function modelId(card, weights) {
  return `${card.name}#${weights.map((w) => `${w.name}:${w.shape.join('x')}`).join(',')}`;
}

/** @param {string} userId @param {string} deviceId @param {string} model */
export function calibrationKey(userId, deviceId, model) {
  for (const [k, v] of [['userId', userId], ['deviceId', deviceId]]) {
    if (typeof v !== 'string' || !v) throw new TypeError(`${k} must be a non-empty string`);
  }
  return `${userId}|${deviceId}|${model}`;
}

function request(req) {
  return new Promise((resolve, reject) => {
    req.onsuccess = () => resolve(req.result);
    req.onerror = () => reject(req.error ?? new Error('IndexedDB request failed'));
  });
}

/** @param {IDBFactory} [idb] @returns {Promise<IDBDatabase>} */
export function openStore(idb = globalThis.indexedDB) {
  if (!idb) return Promise.reject(new Error('IndexedDB is not available in this context'));
  const req = idb.open(DB_NAME, 1);
  req.onupgradeneeded = () => {
    if (!req.result.objectStoreNames.contains(STORE)) req.result.createObjectStore(STORE, { keyPath: 'key' });
  };
  return request(req);
}

/**
 * @param {string} key
 * @param {{name: string, shape: number[], data: Float32Array}[]} weights
 * @param {object} [meta]
 * @param {IDBFactory} [idb]
 */
export async function saveHead(key, weights, meta = {}, idb = undefined) {
  const db = await openStore(idb);
  try {
    const tx = db.transaction(STORE, 'readwrite');
    const model = key.split('|').slice(2).join('|');
    await request(tx.objectStore(STORE).put({ key, savedAt: new Date().toISOString(), modelId: model, weights, meta }));
  } finally {
    db.close();
  }
}

/** @returns {Promise<{key: string, savedAt: string, modelId: string, weights: {name: string, shape: number[], data: Float32Array}[], meta: object} | null>} */
export async function loadHead(key, idb = undefined) {
  const db = await openStore(idb);
  try {
    const rec = await request(db.transaction(STORE, 'readonly').objectStore(STORE).get(key));
    return rec ?? null;
  } finally {
    db.close();
  }
}

export async function deleteHead(key, idb = undefined) {
  const db = await openStore(idb);
  try {
    await request(db.transaction(STORE, 'readwrite').objectStore(STORE).delete(key));
  } finally {
    db.close();
  }
}
