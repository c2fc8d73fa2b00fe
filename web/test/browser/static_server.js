// A minimal static file server on 127.0.0.1 for the browser tests that need a page or an asset
// host on another origin than `webeyetrack serve` (a different port is a different origin).
// Records every path it served; `cors: true` answers with Access-Control-Allow-Origin: *.

import { createReadStream, statSync } from 'node:fs';
import http from 'node:http';
import path from 'node:path';

const TYPES = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.mjs': 'text/javascript; charset=utf-8',
  '.json': 'application/json', '.wasm': 'application/wasm', '.css': 'text/css', '.png': 'image/png', '.jpg': 'image/jpeg',
  '.bin': 'application/octet-stream', '.data': 'application/octet-stream', '.binarypb': 'application/octet-stream',
};

/**
 * Serve `mounts` (URL prefix -> directory) on a free 127.0.0.1 port.
 * @param {Record<string, string>} mounts  e.g. {'/': dir, '/webeyetrack/': kitDir}; longest prefix wins
 * @param {{cors?: boolean}} [opts]
 * @returns {Promise<{url: string, origin: string, served: string[], stop: () => Promise<void>}>}
 */
export async function startStaticServer(mounts, { cors = false } = {}) {
  const served = [];
  const prefixes = Object.keys(mounts).sort((a, b) => b.length - a.length);
  const server = http.createServer((req, res) => {
    const pathname = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
    const headers = cors ? { 'Access-Control-Allow-Origin': '*' } : {};
    const prefix = prefixes.find((p) => pathname.startsWith(p));
    let file = null;
    if (prefix) {
      const root = path.resolve(mounts[prefix]);
      const candidate = path.resolve(root, `.${path.sep}${pathname.slice(prefix.length)}`);
      if (candidate === root || candidate.startsWith(root + path.sep)) file = candidate;
    }
    let info = null;
    try {
      if (file) info = statSync(file);
      if (info?.isDirectory()) {
        file = path.join(file, 'index.html');
        info = statSync(file);
      }
    } catch {
      info = null;
    }
    if (!info) {
      res.writeHead(404, { ...headers, 'Content-Type': 'text/plain' });
      res.end('not found');
      return;
    }
    served.push(pathname);
    res.writeHead(200, { ...headers, 'Content-Type': TYPES[path.extname(file)] ?? 'application/octet-stream', 'Content-Length': info.size });
    createReadStream(file).pipe(res);
  });
  await new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(0, '127.0.0.1', resolve);
  });
  const { port } = /** @type {import('node:net').AddressInfo} */ (server.address());
  const origin = `http://127.0.0.1:${port}`;
  return {
    url: `${origin}/`,
    origin,
    served,
    stop: () => new Promise((resolve) => {
      server.closeAllConnections?.();
      server.close(() => resolve());
    }),
  };
}
