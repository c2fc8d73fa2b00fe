"""Stage 2: first-order MAML of the gaze head on cached embeddings (encoder frozen).

A task is one training subject: ``k`` support frames adapt the head with ``inner_steps`` plain SGD
steps at ``inner_lr`` on the *adaptation loss* (mean over samples of the squared PoG error, unit
weights: exactly what the browser runs on its calibration dots), then the adapted head's weighted
L2 loss on ``l`` query frames gives the first-order meta-gradient, averaged over
``tasks_per_step`` tasks and applied with Adam at ``outer_lr``.

Support/query sampling (``support_mode``):

* ``pose_group``: support from ONE head-pose cluster of the subject, query from its other clusters
  (deployment: the 9 calibration dots are looked at with a still head, then the head moves).
* ``random``: the paper's split, support and query drawn at random from all the subject's frames.
"""

from __future__ import annotations

import json
import time

import numpy as np
from tqdm import tqdm

from . import keras_modules
from .config import Config
from .model import BlazeGazeModels


def compute_embeddings(models: BlazeGazeModels, prep, batch: int = 64, indices: np.ndarray | None = None) -> np.ndarray:
    """Frozen-encoder embeddings (N, D) of the frames the run uses (``indices``, default
    ``prep.idx`` of all splits; rows of other frames stay zero). Patches are divided by 255."""
    tf, _ = keras_modules()

    @tf.function(reduce_retracing=True)
    def enc(x):
        return models.encoder(tf.cast(x, tf.float32) / 255.0, training=False)

    out = np.zeros((len(prep.ds), models.embedding_dim), dtype=np.float32)
    all_idx = np.unique(np.concatenate(list(prep.idx.values())) if indices is None else indices)
    n = len(all_idx)
    with tqdm(total=n, desc="embeddings", unit="frame", leave=False) as bar:
        for chunk in prep.ds.iter_shard_chunks(all_idx, None):
            patches = prep.ds.patches(chunk)
            for s in range(0, len(chunk), batch):
                out[chunk[s : s + batch]] = enc(patches[s : s + batch]).numpy()
                bar.update(len(chunk[s : s + batch]))
    return out


def sample_task(
    idx: np.ndarray, groups: np.ndarray, k: int, q: int, mode: str, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(support, query) frame indices from one subject's frames ``idx`` with pose groups ``groups``."""
    if len(idx) < k + 1:
        raise ValueError(f"subject has {len(idx)} frames, need at least {k + 1}")
    if mode == "pose_group":
        uniq, counts = np.unique(groups, return_counts=True)
        ok = uniq[counts >= k]
        if len(ok):
            g = rng.choice(ok)
            in_g = idx[groups == g]
            support = rng.choice(in_g, k, replace=False)
            rest = idx[groups != g]
            if len(rest) == 0:  # a single pose group: fall back to the group's other frames
                rest = np.setdiff1d(in_g, support)
            query = rng.choice(rest, min(q, len(rest)), replace=False)
            return support, query
    perm = rng.permutation(idx)
    return perm[:k], perm[k : k + q]


class HeadMAML:
    """Functional gaze head (same maths as the Keras Dense layers) with FOMAML and adaptation."""

    def __init__(self, models: BlazeGazeModels, cfg: Config):
        self.tf, self.keras = keras_modules()
        self.models = models
        self.cfg = cfg
        self.vars = models.head.trainable_variables
        tf = self.tf

        def forward(ws, x):
            h = x
            n = len(ws) // 2
            for i in range(n):
                h = tf.matmul(h, ws[2 * i]) + ws[2 * i + 1]
                if i < n - 1:
                    h = tf.nn.relu(h)
            return h

        def adapt_loss(ws, x, g):
            return tf.reduce_mean(tf.reduce_sum(tf.square(forward(ws, x) - g), axis=-1))

        def adapt(ws, x, g, lr, steps):
            ws = list(ws)
            for _ in range(steps):
                with tf.GradientTape() as tape:
                    tape.watch(ws)
                    loss = adapt_loss(ws, x, g)
                grads = tape.gradient(loss, ws)
                ws = [w - lr * gr for w, gr in zip(ws, grads, strict=True)]
            return ws

        self._forward = forward
        self._adapt_loss = adapt_loss
        self._adapt = adapt

        @tf.function(reduce_retracing=True)
        def meta_grads(xs, gs, xq, gq, wq, lr, steps):
            ws = [tf.identity(v) for v in self.vars]
            adapted = adapt(ws, xs, gs, lr, steps)
            with tf.GradientTape() as tape:
                tape.watch(adapted)
                pred = forward(adapted, xq)
                loss = tf.reduce_mean(wq * tf.reduce_sum(tf.square(pred - gq), axis=-1))
            return tape.gradient(loss, adapted), loss

        self._meta_grads = meta_grads
        self._adapt_fns: dict[int, object] = {}

    def adapt_weights(self, x: np.ndarray, g: np.ndarray, lr: float, steps: int, start=None) -> list[np.ndarray]:
        """Head weights after ``steps`` SGD steps of the adaptation loss on (x = [emb, pose], g)."""
        tf = self.tf
        if steps not in self._adapt_fns:
            self._adapt_fns[steps] = tf.function(
                lambda ws, x, g, lr: self._adapt(ws, x, g, lr, steps), reduce_retracing=True
            )
        ws = [tf.constant(w) for w in (start if start is not None else self.get())]
        if len(x) == 0 or steps == 0:
            return [w.numpy() for w in ws]
        out = self._adapt_fns[steps](ws, tf.constant(x, tf.float32), tf.constant(g, tf.float32),
                                     tf.constant(lr, tf.float32))
        return [w.numpy() for w in out]

    def predict(self, ws: list[np.ndarray], x: np.ndarray) -> np.ndarray:
        return self._forward([self.tf.constant(w) for w in ws], self.tf.constant(x, self.tf.float32)).numpy()

    def get(self) -> list[np.ndarray]:
        return [v.numpy() for v in self.vars]

    def set(self, ws: list[np.ndarray]) -> None:
        for v, w in zip(self.vars, ws, strict=True):
            v.assign(w)

    def meta_train(
        self,
        feats: np.ndarray,
        target: np.ndarray,
        weight: np.ndarray,
        subj_frames: dict[str, tuple[np.ndarray, np.ndarray]],
        inner_lr: float,
        mode: str,
        steps: int,
        desc: str = "maml",
    ) -> list[float]:
        """Meta-train the head variables in place; returns the query-loss history (per outer step)."""
        tf = self.tf
        m = self.cfg.maml
        opt = self.keras.optimizers.Adam(m.outer_lr)
        rng = np.random.default_rng(self.cfg.seed + 17)
        names = sorted(subj_frames)
        hist = []
        lr_t = tf.constant(inner_lr, tf.float32)
        for _ in tqdm(range(steps), desc=desc, unit="step", leave=False):
            acc = None
            tot = 0.0
            for s in rng.choice(names, m.tasks_per_step, replace=len(names) < m.tasks_per_step):
                idx, groups = subj_frames[s]
                sup, qry = sample_task(idx, groups, m.support_size, m.query_size, mode, rng)
                g, loss = self._meta_grads(
                    tf.constant(feats[sup]), tf.constant(target[sup]), tf.constant(feats[qry]),
                    tf.constant(target[qry]), tf.constant(weight[qry]), lr_t, m.inner_steps,
                )
                acc = g if acc is None else [a + b for a, b in zip(acc, g, strict=True)]
                tot += float(loss)
            opt.apply_gradients(zip([a / m.tasks_per_step for a in acc], self.vars, strict=True))
            hist.append(tot / m.tasks_per_step)
        return hist

    def evaluate(
        self, feats, target, subj_frames, inner_lr: float, mode: str, tasks_per_subject: int, seed: int
    ) -> dict:
        """Mean query PoG error (normalised units) before and after adaptation, over sampled tasks."""
        m = self.cfg.maml
        rng = np.random.default_rng(seed)
        start = self.get()
        pre, post = [], []
        for s in sorted(subj_frames):
            idx, groups = subj_frames[s]
            for _ in range(tasks_per_subject):
                sup, qry = sample_task(idx, groups, m.support_size, m.query_size, mode, rng)
                pre.append(np.linalg.norm(self.predict(start, feats[qry]) - target[qry], axis=1).mean())
                ws = self.adapt_weights(feats[sup], target[sup], inner_lr, m.inner_steps, start)
                post.append(np.linalg.norm(self.predict(ws, feats[qry]) - target[qry], axis=1).mean())
        return {"before": float(np.mean(pre)), "after": float(np.mean(post))}


def subject_frames(prep, split: str, indices: np.ndarray | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{subject: (frame ids, pose groups)} of a split (or of ``indices``, frames of that split)."""
    f = prep.ds.frames
    out = {}
    for idx_s in [prep.idx[split] if indices is None else indices]:
        subj = f["subject"][idx_s]
        for s in np.unique(subj):
            ids = idx_s[subj == s]
            if len(ids) > prep.cfg.maml.support_size:
                out[str(s)] = (ids, f["pose_group"][ids])
    return out


def embedding_variance_floor(emb: np.ndarray, subjects: dict[str, tuple[np.ndarray, np.ndarray]], min_frames: int,
                             fraction: float) -> dict:
    """The embedding readout's variance floor (``webeyetrack/tracker/correction.py``): ``fraction``
    of the median, over the subjects' pose groups (one still-head window each, gaze all over the
    screen: what a calibration sees) of at least ``min_frames`` frames, of the mean per-dimension
    variance of their embeddings ``emb``. ``subjects`` as ``subject_frames`` gives them. A real
    calibration's variance is near that median; a face whose eyes do not move has far less."""
    if not fraction > 0:
        raise ValueError(f"embedding variance floor: fraction must be > 0, got {fraction}")
    per_group = []
    for ids, groups in subjects.values():
        for g in np.unique(groups):
            x = emb[ids[groups == g]].astype(np.float64)
            if len(x) >= min_frames:
                per_group.append(float(((x - x.mean(axis=0)) ** 2).mean()))
    if not per_group:
        raise ValueError(f"embedding variance floor: no pose group has {min_frames} frames")
    median = float(np.median(per_group))
    return {"floor": fraction * median, "fraction": fraction, "median_pose_group_variance": median,
            "pose_groups": len(per_group)}


def embedding_pose_subspace(emb: np.ndarray, subject: np.ndarray, pose_group: np.ndarray, target: np.ndarray,
                            rank: int, min_frames: int = 4) -> dict:
    """How head movements move the embedding, for the readout's head-movement penalty
    (``webeyetrack/tracker/correction.py``): per subject, the embeddings ``emb`` (N, D) of its pose
    clusters are modelled as ``e = c_group + t B_subject`` (a cluster's offset plus a linear effect
    of the gaze target ``t``, (N, 2), shared by the subject's clusters and fitted on the
    within-cluster deviations), and the cluster offsets, centred per subject, are what moving the
    head does to the embedding at equal gaze. Returns the top ``rank`` principal directions of those
    offsets (``basis``, rank x D, orthonormal rows) and their variances (per offset, with one degree
    of freedom per subject removed), with counts and the share of the offsets' variance they hold.
    Clusters of fewer than ``min_frames`` frames and subjects with one cluster are left out."""
    emb = np.asarray(emb, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64).reshape(-1, 2)
    offsets, n_subjects = [], 0
    for s in np.unique(subject):
        ids = np.flatnonzero(subject == s)
        groups = [g for g in np.unique(pose_group[ids]) if (pose_group[ids] == g).sum() >= min_frames]
        if len(groups) < 2:
            continue
        gi = [ids[pose_group[ids] == g] for g in groups]
        e_mean = np.stack([emb[i].mean(axis=0) for i in gi])
        t_mean = np.stack([target[i].mean(axis=0) for i in gi])
        ec = np.concatenate([emb[i] - m for i, m in zip(gi, e_mean, strict=True)])
        tc = np.concatenate([target[i] - m for i, m in zip(gi, t_mean, strict=True)])
        b = np.linalg.solve(tc.T @ tc + 1e-9 * np.eye(2), tc.T @ ec)  # 2 x D, the gaze effect
        c = e_mean - t_mean @ b
        offsets.append(c - c.mean(axis=0))
        n_subjects += 1
    if not offsets:
        raise ValueError(f"embedding pose subspace: no subject has two pose clusters of {min_frames} frames")
    c = np.concatenate(offsets)
    dof = len(c) - n_subjects
    if dof < 1:
        raise ValueError("embedding pose subspace: too few pose clusters")
    _, sv, vt = np.linalg.svd(c, full_matrices=False)
    rank = min(rank, len(sv))
    var = sv**2 / dof
    return {"basis": vt[:rank], "variances": var[:rank], "subjects": n_subjects, "pose_groups": len(c),
            "variance_share": float(var[:rank].sum() / var.sum()), "total_variance": float(var.sum())}


def stage2_embeddings(cfg: Config, prep, what: str):
    """(stage 2's cached embeddings of the run in ``cfg.out_dir``, the run's Prepared): checked
    against the data; ``prep`` is loaded when None; ``what`` names the caller in the errors."""
    from .stage1 import Prepared

    path = cfg.out_path / "stage2" / "embeddings.npy"
    if not path.exists():
        raise FileNotFoundError(f"{path}: {what} needs stage 2's embeddings (run stage 2)")
    prep = prep or Prepared(cfg)
    emb = np.load(path, mmap_mode="r")
    if len(emb) != len(prep.ds):
        raise ValueError(f"{path}: {len(emb)} rows for {len(prep.ds)} frames: the data changed since stage 2")
    return emb, prep


def run_embedding_floor(cfg: Config, prep=None) -> dict:
    """The readout's variance floor of the run in ``cfg.out_dir``, from stage 2's cached
    embeddings of the validation subjects (``prep``: the run's Prepared, loaded when None)."""
    emb, prep = stage2_embeddings(cfg, prep, "the embedding readout's variance floor")
    val = subject_frames(prep, "val") or subject_frames(prep, "train")
    return embedding_variance_floor(emb, val, cfg.maml.support_size, cfg.maml.correction_embedding_floor_fraction)


def run_response_map(cfg: Config, models: BlazeGazeModels, prep=None) -> dict:
    """The response map of the run in ``cfg.out_dir`` (``training/blazegaze/response_map.py``'s
    ``response_knots``): ``models.head`` (the meta-learned head, unadapted) on stage 2's cached
    embeddings and the pose inputs of the validation subjects (the training subjects when there are
    none), each subject's mean offset removed. Returns the knots and what they came from."""
    from .response_map import response_knots

    emb, prep = stage2_embeddings(cfg, prep, "the response map")
    subjects = subject_frames(prep, "val") or subject_frames(prep, "train")
    idx = np.sort(np.concatenate([ids for ids, _ in subjects.values()]))
    pred = models.head.predict([np.asarray(emb[idx], np.float32), prep.pose[idx].astype(np.float32)], batch_size=1024,
                               verbose=0)
    knots = response_knots(pred, prep.target[idx], prep.ds.frames["subject"][idx],
                           min_frames=cfg.maml.correction_response_min_frames)
    return {"knots": knots, "frames": int(len(idx)), "subjects": len(subjects)}


def run_embedding_pose_subspace(cfg: Config, prep=None) -> dict:
    """The readout's head-movement subspace of the run in ``cfg.out_dir`` (``embedding_pose_subspace``
    on stage 2's cached embeddings of the validation subjects, the training subjects when there are
    none), rank ``maml.correction_embedding_pose_rank``."""
    emb, prep = stage2_embeddings(cfg, prep, "the readout's pose subspace")
    idx = prep.idx["val"] if len(prep.idx["val"]) else prep.idx["train"]
    f = prep.ds.frames
    return embedding_pose_subspace(np.asarray(emb[idx]), np.asarray([str(s) for s in f["subject"][idx]]),
                                   np.asarray(f["pose_group"][idx]), prep.target[idx], cfg.maml.correction_embedding_pose_rank)


def stage2_train_indices(prep, max_groups: int, seed: int) -> np.ndarray:
    """Training frames stage 2 meta-trains on: all, or ``max_groups`` whole pose groups per subject."""
    idx = prep.idx["train"]
    if not max_groups:
        return idx
    f = prep.ds.frames
    rng = np.random.default_rng(seed)
    keep = []
    for s in np.unique(f["subject"][idx]):
        ids = idx[f["subject"][idx] == s]
        groups = np.unique(f["pose_group"][ids])
        chosen = rng.choice(groups, min(max_groups, len(groups)), replace=False)
        keep.append(ids[np.isin(f["pose_group"][ids], chosen)])
    return np.sort(np.concatenate(keep))


def choose_run(runs: list[dict], support_mode: str, tie_tolerance: float = 0.0) -> dict:
    """The stage-2 run to keep: the lowest validation error under ``support_mode``'s protocol
    ("random": the random-split error; otherwise the pose-group one), among the runs of that mode
    (all runs for "best"). Runs within ``tie_tolerance`` (relative) of the lowest count as tied, and
    the tie goes to the smallest inner rate, then to the lower error: a smaller rate moves the head
    less in a session, and a difference that small on the validation subjects is not evidence
    (docs/training/identity_split/painted_full/README.md: rates 0.001 and 0.01 at 0.15853 and
    0.15850, and 0.001 the better one in sessions)."""
    cands = [r for r in runs if support_mode == "best" or r["support_mode"] == support_mode]
    if not cands:
        raise ValueError(f"stage 2: no run with support_mode {support_mode!r}")
    score = (lambda r: r["val_random"]["after"]) if support_mode == "random" else (lambda r: r["val_pose_group"]["after"])
    lowest = min(score(r) for r in cands)
    tied = [r for r in cands if score(r) <= lowest * (1.0 + tie_tolerance)]
    return min(tied, key=lambda r: (r["inner_lr"], score(r)))


def train_stage2(cfg: Config, prep, models: BlazeGazeModels) -> dict:
    """Meta-train the head; sweep inner rates and both support modes on validation subjects.

    Leaves the chosen meta-learned head in ``models`` and writes ``OUT/stage2/head.h5`` and
    ``OUT/stage2/summary.json`` (the sweep, the comparison of support modes, the chosen procedure).
    """
    out = cfg.out_path / "stage2"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    train_idx = stage2_train_indices(prep, cfg.maml.max_train_groups_per_subject, cfg.seed + 5)
    used = np.concatenate([train_idx, prep.idx["val"], prep.idx["test"]])
    emb = compute_embeddings(models, prep, indices=used)
    np.save(out / "embeddings.npy", emb)
    feats = np.concatenate([emb, prep.pose], axis=1).astype(np.float32)
    target, weight = prep.target, prep.weight
    train_s = subject_frames(prep, "train", train_idx)
    val_s = subject_frames(prep, "val") or train_s
    if not train_s:
        raise ValueError("stage 2: no training subject has more than support_size frames")
    maml = HeadMAML(models, cfg)
    stage1_head = maml.get()
    m = cfg.maml
    rates = list(m.inner_lr_sweep) or [m.inner_lr]
    runs = []
    for mode in ("pose_group", "random"):
        for lr in rates:
            maml.set(stage1_head)
            base = maml.evaluate(feats, target, val_s, lr, "pose_group", m.val_tasks_per_subject, cfg.seed + 1)
            hist = maml.meta_train(feats, target, weight, train_s, lr, mode, m.steps, f"maml {mode} lr={lr:g}")
            res = {
                "support_mode": mode,
                "inner_lr": lr,
                "stage1_head_val_pose_group": base,
                "val_pose_group": maml.evaluate(feats, target, val_s, lr, "pose_group", m.val_tasks_per_subject, cfg.seed + 1),
                "val_random": maml.evaluate(feats, target, val_s, lr, "random", m.val_tasks_per_subject, cfg.seed + 1),
                "final_query_loss": float(np.mean(hist[-max(1, len(hist) // 10):])),
                "weights": maml.get(),
            }
            runs.append(res)
            print(
                f"stage2 {mode:10s} inner_lr={lr:<8g} val error (norm) pose_group protocol: "
                f"stage1 head {base['before']:.4f} -> {base['after']:.4f} adapted | meta-learned "
                f"{res['val_pose_group']['before']:.4f} -> {res['val_pose_group']['after']:.4f}; "
                f"random protocol -> {res['val_random']['after']:.4f}"
            )
    best = choose_run(runs, m.support_mode, m.inner_lr_tie_tolerance)
    maml.set(best["weights"])
    models.head.save_weights(str(out / "head.h5"))
    summary = {
        "seconds": time.time() - t0,
        "chosen": {"support_mode": best["support_mode"], "inner_lr": best["inner_lr"],
                   "inner_steps": m.inner_steps, "support_size": m.support_size},
        "runs": [{k: v for k, v in r.items() if k != "weights"} for r in runs],
        "config": {k: getattr(m, k) for k in ("steps", "tasks_per_step", "support_size", "query_size",
                                              "inner_steps", "outer_lr", "support_mode",
                                              "inner_lr_tie_tolerance")},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def load_stage2(cfg: Config, models: BlazeGazeModels) -> dict:
    out = cfg.out_path / "stage2"
    if not (out / "head.h5").exists():
        raise FileNotFoundError(f"{out / 'head.h5'}: run stage 2 first")
    models.head.load_weights(str(out / "head.h5"))
    return json.loads((out / "summary.json").read_text())
