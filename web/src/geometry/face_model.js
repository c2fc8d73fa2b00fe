// MediaPipe's canonical face model (extracted at build time from npm @mediapipe/face_mesh into
// face_geometry.json by `webeyetrack build-assets`). Twin of webeyetrack/geometry/face_model.py.
// The JSON is in MediaPipe's frame (x viewer-right, y up, z towards viewer; cm); FaceModel turns it
// into the head frame (x subject's left, y down, z into the head) by flipping y and z.

/** Default URL of the canonical face (served by `webeyetrack serve` from webeyetrack/assets). */
export const DEFAULT_FACE_GEOMETRY_URL = '/assets/face_geometry.json';

/** The canonical face in the head frame (cm) plus the weighted landmarks for Procrustes. */
export class FaceModel {
  /**
   * @param {Float64Array} vertices  468 x 3 flat, head frame, cm
   * @param {Float64Array} uv  468 x 2 flat texture coordinates
   * @param {Int32Array} triangles  898 x 3 flat vertex indices
   * @param {Int32Array} procrustesIds  33 landmark indices
   * @param {Float64Array} procrustesWeights  33 weights
   */
  constructor(vertices, uv, triangles, procrustesIds, procrustesWeights) {
    this.vertices = vertices;
    this.uv = uv;
    this.triangles = triangles;
    this.procrustesIds = procrustesIds;
    this.procrustesWeights = procrustesWeights;
    Object.freeze(this);
  }

  /**
   * From the parsed face_geometry.json document.
   * @param {{vertices: number[][], uv: number[][], triangles: number[][], procrustes: number[][]}} doc
   * @returns {FaceModel}
   */
  static fromJSON(doc) {
    if (!doc || !Array.isArray(doc.vertices) || doc.vertices.length !== 468 || !Array.isArray(doc.procrustes)) {
      throw new Error('face_geometry.json is malformed (expected 468 vertices and a procrustes list)');
    }
    const vertices = new Float64Array(468 * 3);
    doc.vertices.forEach(([x, y, z], i) => {
      // MediaPipe frame -> head frame: diag(1, -1, -1).
      vertices[3 * i] = x;
      vertices[3 * i + 1] = -y;
      vertices[3 * i + 2] = -z;
    });
    const uv = Float64Array.from(doc.uv.flat());
    const triangles = Int32Array.from(doc.triangles.flat());
    const procrustesIds = Int32Array.from(doc.procrustes.map((p) => p[0]));
    const procrustesWeights = Float64Array.from(doc.procrustes.map((p) => p[1]));
    return new FaceModel(vertices, uv, triangles, procrustesIds, procrustesWeights);
  }

  /**
   * Fetch and parse face_geometry.json (browser or worker).
   * @param {string} [url=DEFAULT_FACE_GEOMETRY_URL]
   * @returns {Promise<FaceModel>}
   */
  static async load(url = DEFAULT_FACE_GEOMETRY_URL) {
    const res = await fetch(url);
    if (!res.ok) {
      throw new Error(`cannot load the canonical face from ${url} (HTTP ${res.status}); run \`webeyetrack build-assets\``);
    }
    return FaceModel.fromJSON(await res.json());
  }
}
