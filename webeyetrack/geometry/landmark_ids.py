"""Named MediaPipe FaceMesh landmark groups (478-point topology with iris refinement).

"Right" and "left" are the subject's. The JavaScript twin is web/src/landmark_ids.js.
"""

NOSE_TIP = 4
#: Face width landmarks used by the paper's normalisation (subject's left cheek 356, right 127).
FACE_LEFT_EDGE = 356
FACE_RIGHT_EDGE = 127

RIGHT_EYE_OUTER = 33
RIGHT_EYE_INNER = 133
LEFT_EYE_INNER = 362
LEFT_EYE_OUTER = 263

#: Eye-aspect-ratio points p1..p6 (p1, p4 corners; p2, p3 upper lid; p6, p5 lower lid).
RIGHT_EYE_EAR = (33, 160, 158, 133, 153, 144)
LEFT_EYE_EAR = (362, 385, 387, 263, 373, 380)

#: Iris centre and the four ring points (ring order: one side, top, other side, bottom).
RIGHT_IRIS_CENTER = 468
RIGHT_IRIS_RING = (469, 470, 471, 472)
LEFT_IRIS_CENTER = 473
LEFT_IRIS_RING = (474, 475, 476, 477)
