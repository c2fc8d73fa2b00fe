"""Every constant of the method, in one place, with its source.

"Paper" = ../shared/paper/webeyetrack-paper.tex (WebEyeTrack). Values marked "ours" are this
project's choices; the reason is given next to them. The JavaScript twin is web/src/constants.js
and must hold the same values (the parity tests check the outputs that depend on them).
"""

# --- Metric face reconstruction (paper, Method: "Metric Face Reconstruction and Headpose") ------
#: Human iris diameter used to give the face a metric scale (paper, after Wen et al. 2020), cm.
IRIS_DIAMETER_CM = 1.2
#: Initial depth of the radial-Procrustes refinement (paper, after Cheng et al. 2021), cm.
DEPTH_INIT_CM = 60.0
#: Paper's step gain beta. Kept for reference only: the paper's printed update averages *unit*
#: vectors, so it can move at most beta cm per step and never exceeds its own stop tolerance
#: (0.25 cm); we use the similar-triangles step its text describes (see head_pose.py).
PAPER_DEPTH_BETA = 0.1
#: Cap on one depth update (paper: Delta_max), cm.
DEPTH_STEP_CAP_CM = 5.0
#: Stop when the depth update is below this (paper), cm.
DEPTH_TOLERANCE_CM = 0.25
#: Iteration cap of the depth refinement (paper).
DEPTH_MAX_ITERATIONS = 10

#: Orthogonal-iteration steps refining the head rotation in perspective (ours; see head_pose.py).
#: A fixed count, not a tolerance, so Python and JavaScript take exactly the same steps.
ROTATION_REFINE_ITERATIONS = 20

#: Head-pose estimator (ours; issue #13). ``"paper"``: the steps above with the iris size as the
#: mean of both iris-ring diameters and the rotation refinement weighted by MediaPipe's 33
#: Procrustes weights; the default for a geometry that no model card configures (the trackers
#: and the dataset writer run a model card's ``geometry.head_pose_method``, and the shipped card
#: names "perspective").
#: ``"perspective"``: the iris size from the horizontal ring diameters only (the vertical ones
#: follow the lids: 14 % short on renders) and the rotation refinement with equal weights on the
#: same 33 landmarks (MediaPipe's weights put a third on the nose wings and jaw points); on renders
#: 3.3 vs 4.6 deg median rotation error and a depth bias of -4 % instead of +5 %
#: (benchmarks/headpose_accuracy.py, docs/headpose/README.md); in sessions 2.45 vs 4.05 deg and a
#: distance error of 4.8 vs 9.1 % (benchmarks/headpose_sessions.py, docs/headpose/sessions/).
#: Changing it changes BlazeGaze's inputs.
HEAD_POSE_METHOD = "paper"
HEAD_POSE_METHODS = ("paper", "perspective")

# --- Face scale over time (ours: the paper freezes nothing explicitly; per-frame iris sizes are a
# few pixels and noisy, so the per-person face width is a robust running median) --------------
#: Frames kept by the running face-width median.
FACE_SCALE_WINDOW = 120
#: Only frames with |yaw| and |pitch| below this feed the face-width estimate, deg.
FACE_SCALE_MAX_ANGLE_DEG = 25.0
#: Plausible human face widths (landmarks 127-356), cm; estimates outside are rejected.
FACE_WIDTH_RANGE_CM = (10.0, 19.0)

# --- Measurability (ours) -----------------------------------------------------------------------
#: Below this iris diameter the face is too small to measure (eye patch would be mostly blur), px.
MIN_IRIS_DIAMETER_PX = 4.0

# --- Eye state (paper: eye aspect ratio; threshold as in Soukupova & Cech 2016) -----------------
#: Mean EAR of both eyes below this means the eyes are closed (blink).
EAR_CLOSED_THRESHOLD = 0.2

# --- Camera (ours) --------------------------------------------------------------------------------
#: Horizontal field of view assumed when the focal length is unknown, deg. Laptop and USB webcams
#: range from about 55 to 70 deg horizontally; 60 deg is the middle of that range.
DEFAULT_HFOV_DEG = 60.0

# --- Eye patch (paper, Implementation: "Neural Networks": 128 x 512 x 3 input) -------------------
EYE_PATCH_HEIGHT = 128
EYE_PATCH_WIDTH = 512
#: Width of the eye-patch rectangle in the face plane, as a multiple of the distance between the
#: two eye centres (ours: 2.0 covers both eyes, their corners and some skin); height = width / 4.
EYE_PATCH_WIDTH_PER_EYE_DISTANCE = 2.0

# --- Screen (issue #3 default laptop screen) -----------------------------------------------------
DEFAULT_SCREEN_WIDTH_CM = 34.0
DEFAULT_SCREEN_HEIGHT_CM = 19.0
#: Distance from the camera to the screen's top edge, cm.
DEFAULT_CAMERA_OFFSET_CM = 1.0

# --- BlazeGaze output screen (ours) --------------------------------------------------------------
#: The virtual screen the synthetic training targets (and so BlazeGaze's PoG) are normalised on:
#: big enough that every screen the synthetic engine draws (13-27 inch laptops and monitors, camera
#: 0.5-3 cm above the top edge, centred) lies inside it, so a model trained on it covers them all.
#: The model card records it as ``output_screen``; the tracker re-expresses answers on the real
#: screen (geometry/screen.py ``screen_transform``).
MODEL_SCREEN_WIDTH_CM = 62.0
MODEL_SCREEN_HEIGHT_CM = 40.0
MODEL_CAMERA_OFFSET_CM = 0.0
