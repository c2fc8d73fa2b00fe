// Camera access for the demo, with messages a participant can act on.

/**
 * A human-readable explanation of a getUserMedia failure.
 * @param {unknown} err  the rejection of navigator.mediaDevices.getUserMedia
 * @returns {{code: 'denied' | 'no-camera' | 'busy' | 'insecure' | 'unsupported' | 'unknown', message: string}}
 */
export function cameraErrorMessage(err) {
  const name = /** @type {any} */ (err)?.name || '';
  switch (name) {
    case 'NotAllowedError':
    case 'PermissionDeniedError':
      return {
        code: 'denied',
        message:
          'Camera permission was denied. Allow camera access for this site (the camera icon in the address bar) and reload the page.',
      };
    case 'NotFoundError':
    case 'DevicesNotFoundError':
    case 'OverconstrainedError':
      return { code: 'no-camera', message: 'No camera was found. Connect a webcam and reload the page.' };
    case 'NotReadableError':
    case 'TrackStartError':
    case 'AbortError':
      return {
        code: 'busy',
        message: 'The camera could not be started; another application may be using it. Close it and reload.',
      };
    case 'SecurityError':
      return { code: 'insecure', message: 'Camera access needs a secure page (https:// or http://localhost).' };
    case 'TypeError':
      return { code: 'unsupported', message: 'This browser does not support camera access (getUserMedia).' };
    default:
      return { code: 'unknown', message: `The camera could not be started: ${String(/** @type {any} */ (err)?.message || err)}` };
  }
}

/**
 * Ask for the user-facing camera and play it in `video`.
 * @param {HTMLVideoElement} video
 * @param {{width?: number, height?: number}} [size]
 * @returns {Promise<MediaStream>}
 */
export async function startCamera(video, size = { width: 640, height: 480 }) {
  if (!globalThis.navigator?.mediaDevices?.getUserMedia) {
    const err = new TypeError('getUserMedia is not available');
    throw err;
  }
  const stream = await navigator.mediaDevices.getUserMedia({
    audio: false,
    video: { facingMode: 'user', width: { ideal: size.width }, height: { ideal: size.height } },
  });
  video.srcObject = stream;
  await video.play();
  if (!video.videoWidth) {
    await new Promise((resolve) => video.addEventListener('loadedmetadata', resolve, { once: true }));
  }
  return stream;
}
