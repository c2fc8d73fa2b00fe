// Named MediaPipe FaceMesh landmark groups (478-point topology with iris refinement).
// Twin of webeyetrack/geometry/landmark_ids.py: same names (UPPER_SNAKE in both languages) and values.
// "Right" and "left" are the subject's.

/** Landmarks per face with iris refinement (468 mesh + 2 x 5 iris). */
export const NUM_LANDMARKS = 478;

export const NOSE_TIP = 4;
/** Face width landmarks used by the paper's normalisation (subject's left cheek 356, right 127). */
export const FACE_LEFT_EDGE = 356;
export const FACE_RIGHT_EDGE = 127;

export const RIGHT_EYE_OUTER = 33;
export const RIGHT_EYE_INNER = 133;
export const LEFT_EYE_INNER = 362;
export const LEFT_EYE_OUTER = 263;

/** Eye-aspect-ratio points p1..p6 (p1, p4 corners; p2, p3 upper lid; p6, p5 lower lid). */
export const RIGHT_EYE_EAR = Object.freeze([33, 160, 158, 133, 153, 144]);
export const LEFT_EYE_EAR = Object.freeze([362, 385, 387, 263, 373, 380]);

/** Iris centre and the four ring points (ring order: one side, top, other side, bottom). */
export const RIGHT_IRIS_CENTER = 468;
export const RIGHT_IRIS_RING = Object.freeze([469, 470, 471, 472]);
export const LEFT_IRIS_CENTER = 473;
export const LEFT_IRIS_RING = Object.freeze([474, 475, 476, 477]);
