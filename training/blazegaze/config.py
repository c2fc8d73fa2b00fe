"""Every BlazeGaze training, export and evaluation option, with its default, in one place.

An experiment is a short YAML file that overrides a few of these defaults, for example::

    data:
      dirs: [data/synth/shards]
    stage1:
      epochs: 2
    maml:
      steps: 300

Sections map onto the dataclasses below (``data``, ``model``, ``stage1``, ``maml``, ``export``,
``eval``, plus top-level ``out_dir`` and ``seed``). Unknown keys are an error, so a typo in an
experiment file fails loudly instead of silently using a default.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from webeyetrack import constants

from .data import IDENTITY_PATTERN


@dataclass
class DataConfig:
    """Where the contract-(2) shards are and how subjects are split (person-independent)."""

    #: Shard directories (each with a ``manifest.json``); subjects of all of them are pooled.
    dirs: list[str] = field(default_factory=lambda: ["data/synth/shards"])
    #: Fractions of *subjects* (not frames) for validation and test; the rest trains.
    val_fraction: float = 0.15
    test_fraction: float = 0.15
    #: Seed of the subject split (independent of the training seed so splits stay fixed).
    split_seed: int = 0
    #: Identity-held-out split (issue #13): when non-empty, every subject of these source
    #: identities is a test subject and no subject of them trains or validates; ``test_fraction``
    #: is then unused and ``val_fraction`` of the other identities' subjects validate. Empty = the
    #: person-independent split above (held-out subjects may share a source identity with training
    #: subjects: for the synthetic engine, variations of the same photo).
    holdout_identities: list[str] = field(default_factory=list)
    #: How a subject id names its source identity: a regular expression whose group 1 is the
    #: identity (the synthetic engine's ids are ``<identity>-v<variation>``); an id that does not
    #: match is its own identity.
    identity_pattern: str = IDENTITY_PATTERN
    #: Use at most this many frames per subject (0 = all), to keep CPU runs short.
    max_per_subject: int = 0
    #: Face origin (cm, camera frame) is divided by this before it enters the gaze head.
    face_origin_scale_cm: float = 50.0
    #: Size of the inverse-frequency grid of sample weights over normalised targets.
    weight_grid: int = 30
    #: Largest sample weight (relative to the mean of 1) so one lonely grid cell cannot dominate.
    weight_clip: float = 10.0
    #: The screen the training targets are normalised on (the synthetic engine's label screen,
    #: constants.MODEL_SCREEN_*; a real dataset's loader may normalise on its own). The model card
    #: records it as ``output_screen``; the tracker re-expresses the model's answer on the
    #: participant's screen with ``screen_transform``. Checked against each shard directory's
    #: manifest when it states one.
    output_screen: dict = field(default_factory=lambda: {
        "width_cm": constants.MODEL_SCREEN_WIDTH_CM, "height_cm": constants.MODEL_SCREEN_HEIGHT_CM,
        "camera_offset_cm": constants.MODEL_CAMERA_OFFSET_CM})


@dataclass
class ModelConfig:
    """BlazeGaze architecture (paper, Implementation "Neural Networks")."""

    patch_height: int = 128
    patch_width: int = 512
    #: Channels of the stem and of the successive BlazeBlock stages.
    stem_channels: int = 24
    stage_channels: list[int] = field(default_factory=lambda: [24, 48, 64, 96, 96])
    #: Strides of the stem and of each stage's first block; their product is the encoder's total
    #: downsampling (32: 128x512 -> 4x16). The paper's layout is 2 and [1, 2, 2, 2, 2]. Moving one
    #: factor 2 from the last stage into the stem (4 and [1, 2, 2, 2, 1], with stem_kernel 4) runs the costly early
    #: layers on a quarter of the pixels: about a quarter of the multiply-adds (issue #12: BlazeGaze
    #: <= 5 ms on one wasm core), the same 4x16 grid and 512-d embedding.
    stem_stride: int = 2
    stage_strides: list[int] = field(default_factory=lambda: [1, 2, 2, 2, 2])
    #: Kernel of the stem conv. It must be at least the stem's stride: TF.js 4.22's wasm backend
    #: computes a conv whose stride exceeds its kernel wrongly (3x3 at stride 4: errors of order 1
    #: against its own cpu backend and Keras), so the fast layout uses 4x4 at stride 4.
    stem_kernel: int = 3
    #: Number of single BlazeBlocks per stage before the stride-2 (double) block.
    blocks_per_stage: int = 1
    #: Channels of the final 1x1 conv; embedding = flatten(H/32 x W/32 x this) = 4*16*8 = 512.
    embedding_channels: int = 8
    head_units: list[int] = field(default_factory=lambda: [16, 16])
    #: Append the landmark eye features (webeyetrack.geometry.frame.EYE_FEATURE_NAMES: iris offsets
    #: in each eye's frame, eye aspect ratios), standardised on the training frames, to the head's
    #: pose input (12 -> 18 values; the card records names, mean and std). Issue #13: on a held-out
    #: identity these transfer where the image embedding does not (docs/training/identity_split/).
    eye_features: bool = False
    #: Dropout on the embedding where the head reads it, in stage 1's training graph only (the
    #: exported models carry no dropout): the head cannot lean on the image alone and keeps using
    #: the pose and eye-feature inputs. 0 = off.
    embedding_dropout: float = 0.0
    decoder_channels: list[int] = field(default_factory=lambda: [32, 24, 16, 16, 8])
    kernel_size: int = 5
    #: Depthwise kernel of each stage (odd, one per stage); empty = ``kernel_size`` everywhere. Stage
    #: 0 runs at the highest resolution: its two 5x5 depthwise convs are about half of the fast
    #: layout's encoder time in TF.js wasm (docs/tracker/encoder_runtime.md), and 3x3 there costs
    #: 0.3-0.45x of 5x5 per layer (issue #12). A warm start from a model with larger kernels takes
    #: their centre (stage1.warm_start).
    stage_kernels: list[int] = field(default_factory=list)

    def kernel_of(self, stage: int) -> int:
        return int(self.stage_kernels[stage]) if self.stage_kernels else int(self.kernel_size)


@dataclass
class Stage1Config:
    """Representation learning: reconstruction + weighted gaze L2 + embedding consistency."""

    epochs: int = 20
    batch_size: int = 8
    learning_rate: float = 1e-3
    #: Exponential decay: lr = learning_rate * decay_rate ** (step / decay_steps).
    decay_rate: float = 0.95
    #: Steps per decay; 0 means "one epoch".
    decay_steps: int = 0
    beta_reconstruction: float = 1.0
    beta_gaze: float = 1.0
    beta_consistency: float = 0.1
    #: Augmentation of the eye patch (training only).
    augment: bool = True
    brightness: float = 0.15
    contrast: float = 0.2
    noise_std: float = 0.02
    max_shift_px: int = 4
    #: Appearance augmentation (issue #13: faces the engine never renders), all off by default so
    #: that a config without them trains as before. Per-channel gain in [1 - c, 1 + c] (white
    #: balance, skin tone).
    colour_gain: float = 0.0
    #: Mix toward the patch's own grayscale with a weight drawn from [0, saturation].
    saturation: float = 0.0
    #: Gamma exp(u), u in [-gamma, gamma] (exposure curve, skin and lid shading).
    gamma: float = 0.0
    #: Probability of a 3x3 binomial blur (focus, webcam compression).
    blur_prob: float = 0.0
    #: Probability of random spectacle frames (rims, bridge, temple arms) drawn on a training patch
    #: (issue #13; ``occluders.py``). The reconstruction target stays the patch without them.
    frames_prob: float = 0.0
    #: Warm start (issue #12: a cheaper encoder layout from a trained model): an .h5 of a model
    #: whose layers are loaded by name into the training model before epoch 1 (a shipped
    #: ``keras/blazegaze.h5`` gives encoder and head; layers it lacks, the decoder, stay fresh).
    #: Strides do not change the weights' shapes, so another layout can start from them. "" = none.
    init_weights: str = ""
    #: Embedding distillation: a saved encoder (.h5, patch -> embedding, e.g. a shipped
    #: ``keras/encoder.h5``) whose embedding of the same augmented patch the model's embedding is
    #: pulled toward, by ``beta_distill`` times the squared error relative to the teacher
    #: embedding's mean square over the batch (1 = as far as zero is). The head, the readout and
    #: the card's variance floor all read the embedding, so a student that reproduces it behaves
    #: like its teacher. "" = none.
    distill_teacher: str = ""
    beta_distill: float = 0.0
    #: How training batches are drawn: "frames" (shuffled frames, ``batch_size`` a step) or
    #: "tasks" (issue #13: ``task_batch`` calibration tasks a step, each one training subject's
    #: ``task_support`` frames of ONE head-pose group followed by ``task_query`` frames of its
    #: other pose groups, from ``task_window_shards`` shards read together).
    batching: str = "frames"
    task_support: int = 9
    task_query: int = 9
    task_batch: int = 1
    task_window_shards: int = 3
    #: Calibrated-task loss (needs ``batching: tasks``): per task, the deployed output correction
    #: (per-axis gain and offset, ``maml.correction_gain_ridge`` / ``_offset_ridge``) is fitted in
    #: closed form on the support frames' answers and applied to the query frames' answers; the
    #: loss is their mean squared error after it. What calibration at one pose can fix (a person's
    #: offset, kappa) is not penalised; what changes with the head after it is.
    beta_task: float = 0.0
    #: ... and the embedding readout after the gain and offset, ridge ``maml.correction_embedding_ridge``
    #: (relative to the support's own embedding variance; the card's floor is measured at export).
    task_readout: bool = False
    #: Stop an epoch after this many steps (0 = whole epoch); for smoke runs.
    max_steps_per_epoch: int = 0
    #: Frames per validation pass (0 = all validation frames).
    max_val_samples: int = 0


@dataclass
class MAMLConfig:
    """Stage 2: first-order MAML of the gaze head with the encoder frozen."""

    steps: int = 1000
    #: Tasks (subjects) per outer step.
    tasks_per_step: int = 4
    support_size: int = 9
    query_size: int = 100
    inner_steps: int = 5
    inner_lr: float = 1e-5
    outer_lr: float = 1e-3
    #: "pose_group": support from one head-pose cluster, query from the subject's other clusters
    #: (deployment: calibrate with a still head, then the head moves). "random": the paper's split.
    #: "best": meta-train both and keep the one with the lower validation error under the
    #: deployment protocol (calibrate in one pose group, test on the others).
    support_mode: str = "pose_group"
    #: Inner rates compared on validation subjects before meta-training ([] = use inner_lr only).
    inner_lr_sweep: list[float] = field(default_factory=list)
    #: Rates whose validation error is within this fraction of the sweep's lowest are tied, and the
    #: smallest of them is kept (maml.choose_run).
    inner_lr_tie_tolerance: float = 0.005
    #: Validation tasks per subject when measuring.
    val_tasks_per_subject: int = 4
    #: Meta-train on at most this many pose groups per training subject (0 = all). Stage 2 must
    #: embed every frame it uses with the frozen encoder, which dominates its cost on a CPU;
    #: whole groups are kept so pose_group tasks stay possible. Validation/test frames are all used.
    max_train_groups_per_subject: int = 0
    #: After the head steps, a per-axis output correction (webeyetrack/tracker/correction.py) fitted
    #: on the calibration samples, shrunk toward "no change" by these ridges (multiples of N);
    #: null = no correction. The defaults are the shipped model's, chosen on synthetic sessions of
    #: faces outside every training set (benchmarks/calibration_correction.py): rerun it for a new
    #: model and set the lowest-error pair here.
    correction_gain_ridge: float | None = 0.003
    correction_offset_ridge: float | None = 0.0
    #: Then the embedding readout (correction.py): ridge regression of what is left on the
    #: calibration frames' embeddings, this ridge relative to the embedding's mean variance per
    #: sample; null = none. Chosen like the two ridges above (benchmarks/calibration_correction.py).
    correction_embedding_ridge: float | None = None
    #: The readout's ridge is relative to max(the calibration embeddings' variance, a floor); the
    #: floor is this fraction of the median variance of the validation subjects' pose groups (still
    #: head, gaze over the screen), computed at export and written in the card. Below 1 so that real
    #: calibrations use their own variance; a face whose eyes do not move falls far below it.
    correction_embedding_floor_fraction: float = 0.5
    #: The readout's head-movement penalty (correction.py): its weight mu (null: none) and the
    #: rank of the subspace, measured at export from stage 2's embeddings of the validation
    #: subjects' pose groups (maml.py's embedding_pose_subspace) and written in the card.
    correction_embedding_pose_weight: float | None = None
    correction_embedding_pose_rank: int = 32
    #: The readout fade (correction.py): the readout's weight falls as a Gaussian of the head's
    #: distance from the calibration pose, these scales in cm (face origin) and degrees (yaw, pitch,
    #: roll); null = no fade. Chosen on synthetic sessions (benchmarks/calibration_correction.py,
    #: benchmarks/track_sessions.mjs); needs the readout.
    correction_readout_fade_cm: float | None = None
    correction_readout_fade_deg: float = 5.0
    #: The response map (correction.py): the meta-learned head's mean answer per target bin on the
    #: validation subjects (stage 2's embeddings, each subject's offset removed), measured at export
    #: and written in the card; false: none. ``webeyetrack response-map`` measures it on freshly
    #: rendered unseen faces instead. The shipped card has none (docs/tracker/response_map.md).
    correction_response_map: bool = False
    #: ... a target bin needs this many validation frames to give a knot.
    correction_response_min_frames: int = 30

    def correction_ridges(self) -> tuple[float, float] | None:
        """(gain ridge, offset ridge) of the output correction, or None when there is none."""
        if self.correction_gain_ridge is None:
            return None
        return float(self.correction_gain_ridge), float(self.correction_offset_ridge or 0.0)


@dataclass
class ExportConfig:
    """Where ``webeyetrack export`` writes the TF.js model and its card."""

    out_dir: str = "models_tfjs/blazegaze"
    #: Export also the embedding-input gaze head as its own model (cheap on-device adaptation).
    export_head: bool = True
    #: Free-text caveats copied into the model card (how much data, how long it trained, ...).
    notes: str = ""


@dataclass
class EvalConfig:
    """Held-out evaluation with k calibration samples."""

    ks: list[int] = field(default_factory=lambda: [0, 1, 3, 5, 9])
    #: Repetitions with different calibration draws per subject.
    repeats: int = 3
    #: Which split to evaluate on.
    split: str = "test"
    #: "pose_group" (calibrate within one head pose, test on the others) or "random".
    calibration_mode: str = "pose_group"
    #: Ridge lambda of the WebGazer baseline (WebGazer's own value).
    webgazer_lambda: float = 1e-5
    #: Ridge lambda of the landmark-geometry baseline (on standardised features).
    geometry_lambda: float = 1e-3
    max_frames_per_subject: int = 0


@dataclass
class Config:
    """The whole experiment. ``out_dir`` holds checkpoints, logs, the .h5 files and reports."""

    out_dir: str = "data/runs/blazegaze"
    seed: int = 0
    data: DataConfig = field(default_factory=DataConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    stage1: Stage1Config = field(default_factory=Stage1Config)
    maml: MAMLConfig = field(default_factory=MAMLConfig)
    export: ExportConfig = field(default_factory=ExportConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @property
    def out_path(self) -> Path:
        return Path(self.out_dir)


def _apply(obj: Any, overrides: dict[str, Any], where: str) -> None:
    if not isinstance(overrides, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(overrides).__name__}")
    names = {f.name: f for f in dataclasses.fields(obj)}
    for key, value in overrides.items():
        if key not in names:
            raise ValueError(f"{where}: unknown option {key!r} (known: {', '.join(sorted(names))})")
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            _apply(current, value, f"{where}.{key}")
        else:
            if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if current is not None and not isinstance(value, type(current)):
                raise ValueError(
                    f"{where}.{key}: expected {type(current).__name__}, got {type(value).__name__} ({value!r})"
                )
            setattr(obj, key, value)


def load_config(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Config:
    """Defaults, then the YAML file at ``path`` (if any), then ``overrides`` (same shape)."""
    cfg = Config()
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"config file not found: {p}")
        data = yaml.safe_load(p.read_text()) or {}
        _apply(cfg, data, p.name)
    if overrides:
        _apply(cfg, overrides, "overrides")
    validate(cfg)
    return cfg


def validate(cfg: Config) -> None:
    """Reject option combinations that cannot work, with a message saying why."""
    sc = cfg.data.output_screen
    if set(sc) != {"width_cm", "height_cm", "camera_offset_cm"} or not all(isinstance(v, (int, float)) for v in sc.values()):
        raise ValueError(f"data.output_screen: expected numbers width_cm, height_cm, camera_offset_cm; got {sc!r}")
    if sc["width_cm"] <= 0 or sc["height_cm"] <= 0:
        raise ValueError(f"data.output_screen: sizes must be positive, got {sc!r}")
    m = cfg.model
    if m.patch_height % 32 or m.patch_width % 32:
        raise ValueError("model.patch_height and patch_width must be multiples of 32 (5 stride-2 stages)")
    if len(m.stage_channels) != 5 or len(m.decoder_channels) != 5:
        raise ValueError("model.stage_channels and model.decoder_channels need 5 entries each")
    if m.stage_kernels and (len(m.stage_kernels) != len(m.stage_channels)
                            or any(int(k) != k or k < 1 or k % 2 == 0 for k in m.stage_kernels)):
        raise ValueError(f"model.stage_kernels needs one odd kernel size per stage ({len(m.stage_channels)}), "
                         f"got {m.stage_kernels}")
    if not 0.0 <= m.embedding_dropout < 1.0:
        raise ValueError(f"model.embedding_dropout must be in [0, 1), got {m.embedding_dropout}")
    if cfg.maml.support_mode not in ("pose_group", "random", "best"):
        raise ValueError("maml.support_mode must be 'pose_group', 'random' or 'best'")
    s1 = cfg.stage1
    if s1.batching not in ("frames", "tasks"):
        raise ValueError(f"stage1.batching must be 'frames' or 'tasks', got {s1.batching!r}")
    if s1.beta_task < 0 or (s1.beta_task > 0 and s1.batching != "tasks"):
        raise ValueError("stage1.beta_task must be >= 0 and needs stage1.batching: tasks")
    if s1.batching == "tasks" and (s1.task_support < 2 or s1.task_query < 1 or s1.task_batch < 1
                                   or s1.task_window_shards < 2):
        raise ValueError("stage1 task batches need task_support >= 2, task_query >= 1, task_batch >= 1 "
                         "and task_window_shards >= 2")
    if s1.beta_task > 0 and cfg.maml.correction_ridges() is None:
        raise ValueError("stage1.beta_task fits the output correction: set maml.correction_gain_ridge")
    if s1.task_readout and not (cfg.maml.correction_embedding_ridge or 0) > 0:
        raise ValueError("stage1.task_readout fits the embedding readout: set maml.correction_embedding_ridge > 0")
    fade_cm = cfg.maml.correction_readout_fade_cm
    if fade_cm is not None:
        if not (fade_cm > 0 and cfg.maml.correction_readout_fade_deg > 0):
            raise ValueError("maml.correction_readout_fade_cm and _deg must be > 0")
        if cfg.maml.correction_embedding_ridge is None:
            raise ValueError("maml.correction_readout_fade_cm acts on the embedding readout: set maml.correction_embedding_ridge")
    if cfg.eval.calibration_mode not in ("pose_group", "random"):
        raise ValueError("eval.calibration_mode must be 'pose_group' or 'random'")
    if not 0 <= cfg.data.val_fraction < 1 or not 0 <= cfg.data.test_fraction < 1:
        raise ValueError("data.val_fraction and data.test_fraction must be in [0, 1)")
    ho = cfg.data.holdout_identities
    if not all(isinstance(x, str) and x for x in ho) or len(set(ho)) != len(ho):
        raise ValueError(f"data.holdout_identities: expected distinct non-empty names, got {ho!r}")
    try:
        pat = re.compile(cfg.data.identity_pattern)
    except re.error as exc:
        raise ValueError(f"data.identity_pattern: not a regular expression ({exc})") from exc
    if pat.groups < 1:
        raise ValueError("data.identity_pattern needs a group (group 1 is the identity)")
