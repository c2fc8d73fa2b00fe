// The tracker's video: a MediaStream, an HTMLVideoElement, or the camera opened with getUserMedia.
// Also the camera's identity for the calibration store's key.

/**
 * @typedef {Object} VideoSource
 * @property {HTMLVideoElement} video  playing, with its size known
 * @property {() => void} close  stop the camera if this module opened it (a given stream or video is left alone)
 */

/**
 * Open a source and wait until it plays. Rejects with the browser's reason (e.g. NotAllowedError,
 * NotFoundError) or when the video fails to load.
 * @param {MediaStream | HTMLVideoElement | undefined} source  nothing: open the camera with `constraints`
 * @param {MediaTrackConstraints} constraints
 * @returns {Promise<VideoSource>}
 */
export async function openVideoSource(source, constraints) {
  /** @type {MediaStream | null} */
  let own = null;
  let video;
  if (source instanceof HTMLVideoElement) {
    video = source;
  } else {
    let stream = source;
    if (!stream) {
      if (!navigator.mediaDevices?.getUserMedia) throw new Error('this browser has no camera API (navigator.mediaDevices.getUserMedia)');
      stream = await navigator.mediaDevices.getUserMedia({ video: constraints, audio: false });
      own = stream;
    }
    video = document.createElement('video');
    video.muted = true;
    video.playsInline = true;
    video.srcObject = stream;
  }
  const close = () => {
    if (own) for (const track of own.getTracks()) track.stop();
    own = null;
  };
  try {
    if (video.readyState < 2) await new Promise((resolve, reject) => {
      video.addEventListener('loadeddata', resolve, { once: true });
      video.addEventListener('error', () => reject(new Error('the video source failed to load')), { once: true });
    });
    if (video.paused) await video.play();
  } catch (err) {
    close();
    throw err;
  }
  return { video, close };
}

/**
 * The camera's identity: its label and resolution ('camera@640x480' when it has no label).
 * @param {HTMLVideoElement | null} video
 */
export function cameraId(video) {
  const stream = video?.srcObject;
  const track = typeof MediaStream !== 'undefined' && stream instanceof MediaStream ? stream.getVideoTracks()[0] : null;
  return `${track?.label || 'camera'}@${video?.videoWidth ?? 0}x${video?.videoHeight ?? 0}`;
}

/**
 * Call `onFrame(tMs, captureMs)` for every new video frame until the returned function is called.
 * tMs: the frame's media time (ms). captureMs: when the camera captured it, on performance.now()'s
 * clock (requestVideoFrameCallback's captureTime when the browser gives it, else the callback time).
 * @param {HTMLVideoElement} video
 * @param {(tMs: number, captureMs: number) => void} onFrame
 * @returns {() => void}  stop
 */
export function everyVideoFrame(video, onFrame) {
  let handle = null;
  let stopped = false;
  const rvfc = 'requestVideoFrameCallback' in video;
  const schedule = () => {
    if (stopped) return;
    if (rvfc) {
      handle = video.requestVideoFrameCallback((now, meta) => {
        schedule();
        onFrame(meta.mediaTime * 1000, meta.captureTime ?? now);
      });
    } else {
      handle = requestAnimationFrame((now) => {
        schedule();
        onFrame(video.currentTime * 1000, now);
      });
    }
  };
  schedule();
  return () => {
    stopped = true;
    if (handle === null) return;
    if (rvfc) video.cancelVideoFrameCallback(handle);
    else cancelAnimationFrame(handle);
    handle = null;
  };
}
