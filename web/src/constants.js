// Every constant of the method, in one place. Twin of webeyetrack/constants.py: same names and
// values (see that file for the source of each); the parity tests check the outputs that depend
// on them.

// --- Metric face reconstruction (paper, Method: "Metric Face Reconstruction and Headpose") ---
/** Human iris diameter used to give the face a metric scale, cm. */
export const IRIS_DIAMETER_CM = 1.2;
/** Initial depth of the radial-Procrustes refinement, cm. */
export const DEPTH_INIT_CM = 60.0;
/** Paper's step gain beta (reference only, see webeyetrack/constants.py). */
export const PAPER_DEPTH_BETA = 0.1;
/** Cap on one depth update, cm. */
export const DEPTH_STEP_CAP_CM = 5.0;
/** Stop when the depth update is below this, cm. */
export const DEPTH_TOLERANCE_CM = 0.25;
/** Iteration cap of the depth refinement. */
export const DEPTH_MAX_ITERATIONS = 10;
/** Orthogonal-iteration steps refining the head rotation in perspective (ours; fixed count for parity). */
export const ROTATION_REFINE_ITERATIONS = 20;
/**
 * Head-pose estimator (ours; see webeyetrack/constants.py): 'paper' (the default where no model card
 * names one) or 'perspective' (horizontal iris diameters only, equal-weight rotation refinement; the
 * shipped card's `geometry.head_pose_method`). Changing it changes BlazeGaze's inputs.
 */
export const HEAD_POSE_METHOD = 'paper';
export const HEAD_POSE_METHODS = Object.freeze(['paper', 'perspective']);

// --- Face scale over time (ours) ---
/** Frames kept by the running face-width median. */
export const FACE_SCALE_WINDOW = 120;
/** Only frames with |yaw| and |pitch| below this feed the face-width estimate, deg. */
export const FACE_SCALE_MAX_ANGLE_DEG = 25.0;
/** Plausible human face widths (landmarks 127-356), cm. */
export const FACE_WIDTH_RANGE_CM = Object.freeze([10.0, 19.0]);

// --- Measurability (ours) ---
/** Below this iris diameter the face is too small to measure, px. */
export const MIN_IRIS_DIAMETER_PX = 4.0;

// --- Eye state ---
/** Mean EAR of both eyes below this means the eyes are closed (blink). */
export const EAR_CLOSED_THRESHOLD = 0.2;

// --- Camera (ours) ---
/** Horizontal field of view assumed when the focal length is unknown, deg. */
export const DEFAULT_HFOV_DEG = 60.0;

// --- Eye patch (paper: 128 x 512 x 3 input) ---
export const EYE_PATCH_HEIGHT = 128;
export const EYE_PATCH_WIDTH = 512;
/** Width of the eye-patch rectangle in the face plane, as a multiple of the eye-centre distance. */
export const EYE_PATCH_WIDTH_PER_EYE_DISTANCE = 2.0;

// --- Screen ---
export const DEFAULT_SCREEN_WIDTH_CM = 34.0;
export const DEFAULT_SCREEN_HEIGHT_CM = 19.0;
/** Distance from the camera to the screen's top edge, cm. */
export const DEFAULT_CAMERA_OFFSET_CM = 1.0;

// --- BlazeGaze output screen (ours) ------------------------------------------------------------
/** The virtual screen synthetic training targets (and BlazeGaze's PoG) are normalised on; it holds
 *  every 13-27 in screen the engine draws. Model cards state theirs as `output_screen`. */
export const MODEL_SCREEN_WIDTH_CM = 62.0;
export const MODEL_SCREEN_HEIGHT_CM = 40.0;
export const MODEL_CAMERA_OFFSET_CM = 0.0;
