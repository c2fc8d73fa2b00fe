"""Stage 1, representation learning: encoder + decoder + gaze head trained jointly.

Loss = beta_r * MSE(patch, reconstruction) + beta_g * weighted L2 gaze + beta_c * embedding
consistency (paper eq. 1-5); Adam with exponential learning-rate decay; patch augmentation
(brightness, contrast, Gaussian noise, small shifts; optionally colour gain, desaturation,
gamma and blur, ``stage1.colour_gain`` etc., and random spectacle frames, ``stage1.frames_prob``).
Each epoch writes a checkpoint
(``OUT/stage1/ckpt``, resumable: model, optimiser, epoch, best score), TensorBoard scalars
(``OUT/tb/stage1``) and, when validation improves, ``OUT/stage1/best.h5`` (all weights of the
training model, decoder included). ``stage1.batching: tasks`` draws calibration tasks instead of
shuffled frames, and ``stage1.beta_task`` adds the loss left after fitting the deployed output
correction on each task's support (``task_plan``, ``losses.calibrated_task_loss``; off in the
shipped recipe, docs/training/task_loss/).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from webeyetrack.geometry.frame import EYE_FEATURE_NAMES
from webeyetrack.geometry.screen import Screen

from . import keras_modules
from .config import Config
from .data import ShardDataset, make_split
from .losses import (
    calibrated_task_loss,
    embedding_consistency_loss,
    grid_weights,
    lookup_weights,
    reconstruction_loss,
    weighted_gaze_loss,
)
from .model import BlazeGazeModels, build_models, eye_feature_inputs, pose_features
from .occluders import draw_frames


def check_label_screen(cfg: Config, manifests: list[dict]) -> None:
    """The targets must be normalised on the screen the model card will state (data.output_screen)."""
    want = cfg.data.output_screen
    for man in manifests:
        gen = man.get("generator") or {}
        got = gen.get("label_screen")
        if got is None and gen.get("version") == "synth-1":  # before label screens: the default screen
            d = Screen()
            got = {"width_cm": d.width_cm, "height_cm": d.height_cm, "camera_offset_cm": d.camera_offset_cm}
        if got is None:
            continue
        if any(abs(float(got.get(k, float("nan"))) - float(v)) > 1e-6 for k, v in want.items()):
            raise ValueError(f"shard targets are normalised on {got} but data.output_screen is {want}: "
                             "set data.output_screen to the dataset's label screen")


class Prepared:
    """Dataset, split, pose inputs and sample weights shared by all stages of one run."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.ds = ShardDataset(cfg.data.dirs)
        check_label_screen(cfg, self.ds.manifests)
        self.split = make_split(self.ds.subjects, cfg.data)
        f = self.ds.frames
        self.pose = pose_features(f["head_R"], f["face_origin_cm"], cfg.data.face_origin_scale_cm)
        self.target = f["target_norm"].astype(np.float32)
        self.idx = {
            name: self.ds.indices_for(subs, cfg.data.max_per_subject, cfg.data.split_seed)
            for name, subs in self.split.items()
        }
        if len(self.idx["train"]) == 0:
            raise ValueError("no training frames")
        #: FrameGeometry's head-pose method the shards' inputs came from (one for all shards)
        methods = {(m.get("generator") or {}).get("head_pose_method", "paper") for m in self.ds.manifests}
        if len(methods) != 1:
            raise ValueError(f"the shards were written with different head-pose methods {sorted(methods)}: the "
                             "model's pose inputs must come from one (regenerate with one --head-pose-method)")
        self.head_pose_method = methods.pop()
        #: mean and std of each eye feature over the training frames (None: the model takes none)
        self.eye_norm: dict | None = None
        if cfg.model.eye_features:
            eye = np.asarray(f["eye_features"], np.float64)
            if eye.ndim != 2 or eye.shape[1] != len(EYE_FEATURE_NAMES):
                raise ValueError(f"model.eye_features needs the shards' eye_features column ({len(EYE_FEATURE_NAMES)} "
                                 f"values a frame), got shape {eye.shape}")
            tr = eye[self.idx["train"]]
            mean, std = tr.mean(axis=0), tr.std(axis=0)
            std = np.where(std > 1e-6, std, 1.0)
            self.eye_norm = {"names": list(EYE_FEATURE_NAMES), "mean": [float(v) for v in mean],
                             "std": [float(v) for v in std]}
            self.pose = np.concatenate([self.pose, eye_feature_inputs(eye, mean, std)], axis=1)
        _, self.weight_table = grid_weights(
            self.target[self.idx["train"]], cfg.data.weight_grid, cfg.data.weight_clip
        )
        self.weight = lookup_weights(self.weight_table, self.target)

    def summary(self) -> dict:
        return {
            "dirs": [str(d) for d in self.ds.dirs],
            "frames": {k: int(len(v)) for k, v in self.idx.items()},
            "subjects": self.split,
            "generators": [m.get("generator", {}) for m in self.ds.manifests],
            "eye_features": self.eye_norm,
            "head_pose_method": self.head_pose_method,
        }


def _augment(tf, x, cfg):
    """x: (B,H,W,3) in 0..1. Returns (augmented input, clean reconstruction target).

    With ``stage1.frames_prob``, spectacle frames are drawn on the input before the appearance
    changes (so they are blurred and shaded with the patch) and the target is the same patch
    without them."""
    s = cfg.stage1
    b = tf.shape(x)[0]
    if s.max_shift_px > 0:
        dx = tf.random.uniform([], -s.max_shift_px, s.max_shift_px + 1, dtype=tf.int32)
        dy = tf.random.uniform([], -s.max_shift_px, s.max_shift_px + 1, dtype=tf.int32)
        x = tf.roll(x, shift=[dy, dx], axis=[1, 2])
    shown = draw_frames(tf, x, s.frames_prob) if s.frames_prob > 0 else None
    looks = []  # the appearance changes, drawn once and applied to the patch and its framed copy
    if s.colour_gain > 0:
        gain = tf.random.uniform([b, 1, 1, 3], 1 - s.colour_gain, 1 + s.colour_gain)
        looks.append(lambda im, gain=gain: im * gain)
    if s.saturation > 0:
        w = tf.random.uniform([b, 1, 1, 1], 0.0, s.saturation)

        def desaturate(im, w=w):
            gray = tf.reduce_sum(im * tf.constant([0.299, 0.587, 0.114]), axis=-1, keepdims=True)
            return im * (1 - w) + gray * w

        looks.append(desaturate)
    if s.gamma > 0:
        ex = tf.exp(tf.random.uniform([b, 1, 1, 1], -s.gamma, s.gamma))
        looks.append(lambda im, ex=ex: tf.pow(tf.clip_by_value(im, 1e-4, 1.0), ex))
    if s.blur_prob > 0:
        k1 = tf.constant([0.25, 0.5, 0.25])
        k = tf.tile((k1[:, None] * k1[None, :])[:, :, None, None], [1, 1, 3, 1])
        pick = tf.cast(tf.random.uniform([b, 1, 1, 1]) < s.blur_prob, x.dtype)
        looks.append(lambda im, pick=pick: tf.nn.depthwise_conv2d(im, k, [1, 1, 1, 1], "SAME") * pick + im * (1 - pick))
    bright = tf.random.uniform([b, 1, 1, 1], -s.brightness, s.brightness)
    contrast = tf.random.uniform([b, 1, 1, 1], 1 - s.contrast, 1 + s.contrast)

    def look(im):
        for f in looks:
            im = f(im)
        mean = tf.reduce_mean(im, axis=[1, 2, 3], keepdims=True)
        return tf.clip_by_value((im - mean) * contrast + mean + bright, 0.0, 1.0)

    x = look(x)
    shown = x if shown is None else look(shown)
    noisy = tf.clip_by_value(shown + tf.random.normal(tf.shape(x), stddev=s.noise_std), 0.0, 1.0)
    return noisy, x


#: What each step reports, in order (the summary's and TensorBoard's names).
LOSS_NAMES = ["loss", "recon", "gaze", "consistency", "pog_err_norm", "distill", "task"]


def load_teacher(cfg: Config):
    """The frozen teacher encoder of ``stage1.distill_teacher`` (None when there is none).

    Its embedding must have the model's size, since the student's embedding is compared with it
    (a mismatch fails at the first step with TensorFlow's shape error).
    """
    s = cfg.stage1
    if not s.distill_teacher:
        return None
    _, keras = keras_modules()
    path = Path(s.distill_teacher)
    if not path.is_file():
        raise FileNotFoundError(f"stage1.distill_teacher: {path} is not a file (a saved encoder .h5)")
    teacher = keras.models.load_model(str(path), compile=False)
    teacher.trainable = False
    return teacher


def distillation_loss(tf, emb, teacher_emb):
    """Mean squared difference relative to the teacher embedding's mean square (unitless)."""
    scale = tf.reduce_mean(tf.square(teacher_emb)) + 1e-8
    return tf.reduce_mean(tf.square(emb - teacher_emb)) / scale


def warm_start(models: BlazeGazeModels, path: str, model_cfg=None) -> None:
    """Load the layers of the .h5 at ``path`` by name into the training model (see ``init_weights``).

    With ``model_cfg.stage_kernels`` set, the .h5 may come from the same layout with ``kernel_size``
    everywhere: a depthwise kernel larger than this model's gives its centre (5x5 -> 3x3), every
    other weight must match in shape."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"stage1.init_weights: {p} is not a file (an .h5 of a BlazeGaze model)")
    before = [np.array(w) for w in models.encoder.get_weights()]
    cropped = 0
    if model_cfg is not None and model_cfg.stage_kernels:
        source = build_models(dataclasses.replace(model_cfg, stage_kernels=[]))
        source.train.load_weights(str(p), by_name=True, skip_mismatch=False)
        for layer in models.train.layers:
            src_ws = source.train.get_layer(layer.name).get_weights() if layer.weights else []
            new_ws = []
            for dst, src in zip(layer.get_weights(), src_ws, strict=True):
                if dst.shape != src.shape:
                    kh, kw = dst.shape[:2]
                    ok = (dst.ndim == 4 and dst.shape[2:] == src.shape[2:] and src.shape[0] >= kh
                          and src.shape[1] >= kw and (src.shape[0] - kh) % 2 == 0 and (src.shape[1] - kw) % 2 == 0)
                    if not ok:
                        raise ValueError(f"stage1.init_weights: {layer.name} has shape {src.shape} in {p}, "
                                         f"{dst.shape} here, and is not a larger odd kernel to crop")
                    oh, ow = (src.shape[0] - kh) // 2, (src.shape[1] - kw) // 2
                    src = src[oh:oh + kh, ow:ow + kw]
                    cropped += 1
                new_ws.append(src)
            if new_ws:
                layer.set_weights(new_ws)
    else:
        models.train.load_weights(str(p), by_name=True, skip_mismatch=False)
    after = models.encoder.get_weights()
    loaded = sum(not np.array_equal(a, b) for a, b in zip(before, after, strict=True))
    if loaded == 0:
        raise ValueError(f"stage1.init_weights: {p} has none of the encoder's layers")
    print(f"stage 1: warm start from {p} ({loaded} of {len(after)} encoder weight tensors loaded"
          f"{f', {cropped} depthwise kernels cropped to their centre' if cropped else ''})")


def make_step_fns(models: BlazeGazeModels, cfg: Config, optimizer, teacher=None):
    tf, _ = keras_modules()
    s = cfg.stage1
    if s.beta_distill > 0 and teacher is None:
        raise ValueError("stage1.beta_distill > 0 needs stage1.distill_teacher")

    tasks = s.batching == "tasks"
    ridges = cfg.maml.correction_ridges() or (0.0, 0.0)
    readout_ridge = cfg.maml.correction_embedding_ridge if s.task_readout else None

    def losses(x_in, x_target, pose, g, w, training, task_batch):
        pog, recon, emb = models.train([x_in, pose], training=training)
        lr_ = reconstruction_loss(x_target, recon)
        lg = weighted_gaze_loss(g, pog, w)
        lc = embedding_consistency_loss(emb, g, w)
        total = s.beta_reconstruction * lr_ + s.beta_gaze * lg + s.beta_consistency * lc
        ld = tf.constant(0.0)
        if teacher is not None:
            ld = distillation_loss(tf, emb, tf.stop_gradient(teacher(x_in, training=False)))
            total = total + s.beta_distill * ld
        lt = tf.constant(0.0)
        if task_batch:  # a batch of calibration tasks: the loss after calibration (logged even at beta 0)
            lt = calibrated_task_loss(pog, g, s.task_batch, s.task_support, *ridges, emb, readout_ridge)
            if s.beta_task > 0:
                total = total + s.beta_task * lt
        err = tf.reduce_mean(tf.norm(pog - g, axis=-1))
        return total, lr_, lg, lc, err, ld, lt

    @tf.function(reduce_retracing=True)
    def train_step(x, pose, g, w):
        x = tf.cast(x, tf.float32) / 255.0
        if s.augment:
            x_in, x_target = _augment(tf, x, cfg)
        else:
            x_in, x_target = x, x
        with tf.GradientTape() as tape:
            out = losses(x_in, x_target, pose, g, w, True, tasks)
        grads = tape.gradient(out[0], models.train.trainable_variables)
        optimizer.apply_gradients(zip(grads, models.train.trainable_variables, strict=True))
        return out

    @tf.function(reduce_retracing=True)
    def eval_step(x, pose, g, w):
        x = tf.cast(x, tf.float32) / 255.0
        return losses(x, x, pose, g, w, False, False)

    @tf.function(reduce_retracing=True)
    def eval_task_step(x, pose, g, w):
        x = tf.cast(x, tf.float32) / 255.0
        return losses(x, x, pose, g, w, False, True)

    return train_step, eval_step, eval_task_step


def _batches(prep: Prepared, indices: np.ndarray, batch: int, rng, limit: int = 0):
    n = 0
    for chunk in prep.ds.iter_shard_chunks(indices, rng):
        patches = prep.ds.patches(chunk)
        for start in range(0, len(chunk), batch):
            sel = chunk[start : start + batch]
            if len(sel) < 2:  # consistency loss needs pairs
                continue
            yield patches[start : start + batch], prep.pose[sel], prep.target[sel], prep.weight[sel]
            n += 1
            if limit and n >= limit:
                return


def task_plan(prep: Prepared, indices: np.ndarray, s, rng: np.random.Generator) -> list[tuple[np.ndarray, list]]:
    """The calibration tasks of one pass over ``indices`` (``stage1.batching: tasks``).

    Shards are taken ``s.task_window_shards`` at a time (shuffled by ``rng``); the synthetic engine
    writes each subject's pose groups (still-head windows) into different shards. In a window, every
    pose group of at least 2 frames of a subject with another such group there is the support of one
    task: ``s.task_support`` of its frames, then ``s.task_query`` frames of the subject's other
    groups in the window (drawn with replacement only where there are too few). Returns
    ``[(window frame ids, [task frame ids (support + query,), ...]), ...]``, tasks shuffled.
    """
    idx = np.asarray(indices, dtype=np.int64)
    f = prep.ds.frames
    files = f.shard_file[idx]
    order = rng.permutation(np.unique(files))
    subj, group = f["subject"], f["pose_group"]
    plan = []
    for w in range(0, len(order), s.task_window_shards):
        ids = idx[np.isin(files, order[w : w + s.task_window_shards])]
        tasks = []
        for sub in np.unique(subj[ids]):
            mine = ids[subj[ids] == sub]
            groups = [mine[group[mine] == g] for g in np.unique(group[mine])]
            groups = [g for g in groups if len(g) >= 2]
            if len(groups) < 2:
                continue
            for i, sup in enumerate(groups):
                rest = np.concatenate([g for j, g in enumerate(groups) if j != i])
                tasks.append(np.concatenate([
                    rng.choice(sup, s.task_support, replace=len(sup) < s.task_support),
                    rng.choice(rest, s.task_query, replace=len(rest) < s.task_query)]))
        if tasks:
            plan.append((ids, [tasks[k] for k in rng.permutation(len(tasks))]))
    return plan


def _task_batches(prep: Prepared, plan, tasks_per_batch: int, limit: int = 0):
    """Batches of ``tasks_per_batch`` tasks from ``task_plan``, a window's patches read at once."""
    n = 0
    for ids, tasks in plan:
        rows = {int(i): r for r, i in enumerate(ids)}
        patches = prep.ds.patches(ids)
        for start in range(0, len(tasks) - tasks_per_batch + 1, tasks_per_batch):
            sel = np.concatenate(tasks[start : start + tasks_per_batch])
            yield (patches[[rows[int(i)] for i in sel]], prep.pose[sel], prep.target[sel], prep.weight[sel])
            n += 1
            if limit and n >= limit:
                return


def train_stage1(cfg: Config, prep: Prepared | None = None, resume: bool = True) -> dict:
    """Run stage 1; returns a summary dict (also written to ``OUT/stage1/summary.json``)."""
    tf, keras = keras_modules()
    prep = prep or Prepared(cfg)
    out = cfg.out_path / "stage1"
    out.mkdir(parents=True, exist_ok=True)
    tf.random.set_seed(cfg.seed)
    models = build_models(cfg.model)
    s = cfg.stage1
    teacher = load_teacher(cfg)
    n_train = len(prep.idx["train"])
    tasks = s.batching == "tasks"
    if tasks:  # one pass's tasks (the number barely depends on the shuffle)
        n_tasks = sum(len(t) for _, t in task_plan(prep, prep.idx["train"], s, np.random.default_rng(cfg.seed)))
        if n_tasks < s.task_batch:
            raise ValueError(f"stage1.batching tasks: only {n_tasks} calibration tasks in the training frames "
                             "(a task needs two pose groups of one subject in the same shard window)")
        steps_per_epoch = max(1, n_tasks // s.task_batch)
    else:
        steps_per_epoch = max(1, n_train // s.batch_size)
    if s.max_steps_per_epoch:
        steps_per_epoch = min(steps_per_epoch, s.max_steps_per_epoch)
    schedule = keras.optimizers.schedules.ExponentialDecay(
        s.learning_rate, s.decay_steps or steps_per_epoch, s.decay_rate
    )
    optimizer = keras.optimizers.Adam(schedule)
    epoch_var = tf.Variable(0, dtype=tf.int64, name="epoch")
    best_var = tf.Variable(np.inf, dtype=tf.float64, name="best")
    ckpt = tf.train.Checkpoint(model=models.train, optimizer=optimizer, epoch=epoch_var, best=best_var)
    manager = tf.train.CheckpointManager(ckpt, str(out / "ckpt"), max_to_keep=2)
    if resume and manager.latest_checkpoint:
        ckpt.restore(manager.latest_checkpoint)
        print(f"stage 1: resumed from {manager.latest_checkpoint} at epoch {int(epoch_var.numpy())}")
    elif s.init_weights:
        warm_start(models, s.init_weights, cfg.model)
    train_step, eval_step, eval_task_step = make_step_fns(models, cfg, optimizer, teacher)
    writer = tf.summary.create_file_writer(str(cfg.out_path / "tb" / "stage1"))
    val_idx = prep.idx["val"] if len(prep.idx["val"]) else prep.idx["train"]
    if s.max_val_samples and len(val_idx) > s.max_val_samples:
        val_idx = np.random.default_rng(cfg.seed).choice(val_idx, s.max_val_samples, replace=False)
    history = []
    t0 = time.time()
    summary_path = out / "summary.json"
    prev = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    prev_history, prev_seconds = prev.get("history", []), prev.get("seconds", 0.0)

    def write_summary() -> dict:
        # after every epoch, so a run stopped between epochs keeps its whole history
        first = history[0]["epoch"] if history else 0
        summary = {"history": [h for h in prev_history if h["epoch"] < first] + history,
                   "best_val_gaze_loss": float(best_var.numpy()),
                   "seconds": prev_seconds + time.time() - t0, "data": prep.summary()}
        summary_path.write_text(json.dumps(summary, indent=2))
        return summary

    for epoch in range(int(epoch_var.numpy()), s.epochs):
        rng = np.random.default_rng(cfg.seed * 1000 + epoch)
        sums = np.zeros(len(LOSS_NAMES))
        count = 0
        batches = (_task_batches(prep, task_plan(prep, prep.idx["train"], s, rng), s.task_batch, steps_per_epoch)
                   if tasks else _batches(prep, prep.idx["train"], s.batch_size, rng, steps_per_epoch))
        bar = tqdm(
            batches,
            total=steps_per_epoch,
            desc=f"stage1 epoch {epoch + 1}/{s.epochs}",
            unit="batch",
            leave=False,
        )
        for x, p, g, w in bar:
            vals = [float(v) for v in train_step(x, p, g, w)]
            sums += vals
            count += 1
            if count % 10 == 0:
                post = {"loss": f"{sums[0] / count:.4f}", "err": f"{sums[4] / count:.3f}"}
                if teacher is not None:
                    post["distill"] = f"{sums[5] / count:.3f}"
                if tasks:
                    post["task"] = f"{sums[6] / count:.4f}"
                bar.set_postfix(post)
        train_m = sums / max(count, 1)
        vs = np.zeros(len(LOSS_NAMES))
        vn = 0
        for x, p, g, w in _batches(prep, val_idx, max(s.batch_size, 32), None):
            vs += np.array([float(v) for v in eval_step(x, p, g, w)]) * len(x)
            vn += len(x)
        val_m = vs / max(vn, 1)
        if tasks:  # the loss after calibration on validation subjects' tasks (same tasks every epoch)
            vt, vtn = 0.0, 0
            limit = max(1, (s.max_val_samples or 10**9) // (s.task_batch * (s.task_support + s.task_query)))
            vplan = task_plan(prep, prep.idx["val"] if len(prep.idx["val"]) else prep.idx["train"], s,
                              np.random.default_rng(cfg.seed + 7))
            for x, p, g, w in _task_batches(prep, vplan, s.task_batch, limit):
                vt += float(eval_task_step(x, p, g, w)[6])
                vtn += 1
            val_m[6] = vt / vtn if vtn else float("nan")
        rec = {"epoch": epoch + 1, "train": dict(zip(LOSS_NAMES, train_m.tolist(), strict=True)),
               "val": dict(zip(LOSS_NAMES, val_m.tolist(), strict=True))}
        history.append(rec)
        with writer.as_default():
            for i, nm in enumerate(LOSS_NAMES):
                tf.summary.scalar(f"train/{nm}", train_m[i], step=epoch + 1)
                tf.summary.scalar(f"val/{nm}", val_m[i], step=epoch + 1)
        score = val_m[2]  # weighted gaze loss on validation subjects
        improved = score < float(best_var.numpy())
        if improved:
            best_var.assign(score)
            models.train.save_weights(str(out / "best.h5"))
        epoch_var.assign(epoch + 1)
        manager.save()
        write_summary()
        print(
            f"stage1 epoch {epoch + 1}/{s.epochs}: train loss {train_m[0]:.4f} err {train_m[4]:.4f} | "
            f"val loss {val_m[0]:.4f} gaze {val_m[2]:.4f} err {val_m[4]:.4f}"
            f"{f' task {val_m[6]:.4f}' if tasks else ''}{' *' if improved else ''}"
        )
    if not (out / "best.h5").exists():
        models.train.save_weights(str(out / "best.h5"))
    old = out / "summary.json"
    if old.exists() and not history:
        return json.loads(old.read_text())
    return write_summary()


def load_stage1(cfg: Config) -> BlazeGazeModels:
    """Models with the best stage-1 weights of ``cfg.out_dir``."""
    path = Path(cfg.out_path / "stage1" / "best.h5")
    if not path.exists():
        raise FileNotFoundError(f"{path}: run stage 1 first (webeyetrack train --config ...)")
    models = build_models(cfg.model)
    models.train.load_weights(str(path))
    return models
