// Small dense linear algebra the geometry core needs (no framework, Worker-safe).

/**
 * Eigen-decomposition of a real symmetric n x n matrix by the cyclic Jacobi method.
 *
 * Each rotation zeroes one off-diagonal pair; sweeps repeat until the off-diagonal mass is below
 * `tol` times the matrix norm (converges quadratically; 4x4 needs about 4-6 sweeps).
 *
 * @param {number[][]} A  symmetric matrix (rows); not modified
 * @param {{tol?: number, maxSweeps?: number}} [opts]
 * @returns {{values: number[], vectors: number[][]}}  values[k] with eigenvector column k of
 *   `vectors` (vectors[i][k]), sorted by decreasing eigenvalue
 */
export function jacobiEigenSymmetric(A, opts = {}) {
  const tol = opts.tol ?? 1e-15;
  const maxSweeps = opts.maxSweeps ?? 60;
  const n = A.length;
  // Flat row-major copies (a[i * n + j]): the same arithmetic in the same order as on rows, without
  // the nested arrays, which made this the head pose's costliest function (it runs 21 times a frame).
  const a = new Float64Array(n * n);
  const v = new Float64Array(n * n);
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) a[i * n + j] = A[i][j];
    v[i * n + i] = 1;
  }
  let norm = 0;
  for (let i = 0; i < n * n; i++) norm += a[i] * a[i];
  const threshold = tol * tol * Math.max(norm, 1e-300);
  for (let sweep = 0; sweep < maxSweeps; sweep++) {
    let off = 0;
    for (let p = 0; p < n; p++) for (let q = p + 1; q < n; q++) off += 2 * a[p * n + q] * a[p * n + q];
    if (off <= threshold) break;
    for (let p = 0; p < n - 1; p++) {
      for (let q = p + 1; q < n; q++) {
        const apq = a[p * n + q];
        if (apq === 0) continue;
        // Rotation angle that zeroes a[p][q]: tan(2 theta) = 2 a_pq / (a_qq - a_pp).
        const theta = (a[q * n + q] - a[p * n + p]) / (2 * apq);
        const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
        const c = 1 / Math.sqrt(t * t + 1);
        const s = t * c;
        for (let k = 0; k < n; k++) {
          const akp = a[k * n + p], akq = a[k * n + q];
          a[k * n + p] = c * akp - s * akq;
          a[k * n + q] = s * akp + c * akq;
        }
        for (let k = 0; k < n; k++) {
          const apk = a[p * n + k], aqk = a[q * n + k];
          a[p * n + k] = c * apk - s * aqk;
          a[q * n + k] = s * apk + c * aqk;
        }
        for (let k = 0; k < n; k++) {
          const vkp = v[k * n + p], vkq = v[k * n + q];
          v[k * n + p] = c * vkp - s * vkq;
          v[k * n + q] = s * vkp + c * vkq;
        }
      }
    }
  }
  const order = Array.from({ length: n }, (_, i) => i).sort((i, j) => a[j * n + j] - a[i * n + i]);
  return {
    values: order.map((i) => a[i * n + i]),
    vectors: Array.from({ length: n }, (_, r) => order.map((i) => v[r * n + i])),
  };
}

/**
 * Rotation matrix of a unit quaternion (w, x, y, z).
 * @param {number} w @param {number} x @param {number} y @param {number} z
 * @returns {number[][]}
 */
export function quaternionToMatrix(w, x, y, z) {
  const n = Math.sqrt(w * w + x * x + y * y + z * z);
  w /= n; x /= n; y /= n; z /= n;
  return [
    [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
    [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
    [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
  ];
}

/** Determinant of a 3x3 matrix. @param {number[][]} M */
export function det3(M) {
  return (
    M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
    M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
    M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])
  );
}
