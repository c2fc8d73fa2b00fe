"""``webeyetrack train``, ``webeyetrack export`` and ``webeyetrack eval`` (BlazeGaze).

    webeyetrack train --config training/configs/synth.yaml [--stage all|1|2] [--fresh]
    webeyetrack export --config training/configs/synth.yaml [--out models_tfjs/blazegaze]
    webeyetrack eval --config training/configs/synth.yaml
    webeyetrack response-map --model models_tfjs/blazegaze --write-card
    webeyetrack convert-dataset mpiifacegaze /data/MPIIFaceGaze --out data/mpiifacegaze
    webeyetrack convert-dataset webeyetrack-recordings study-1_dataset.zip --out data/lab

Run ``eval`` before ``export`` so that the model card carries the measured errors.

``--set section.key=value`` (repeatable) overrides one option after the YAML file, e.g.
``--set stage1.epochs=1 --set data.dirs=[data/synth/shards]`` (values are parsed as YAML).
"""

from __future__ import annotations

import argparse
import json


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", help="YAML experiment file (defaults: training/blazegaze/config.py)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one option, e.g. stage1.epochs=2 (repeatable)")


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train BlazeGaze (stage 1 representation + stage 2 MAML)")
    _add_common(p)
    p.add_argument("--stage", choices=["all", "1", "2"], default="all")
    p.add_argument("--fresh", action="store_true", help="ignore stage-1 checkpoints and start over")
    p.set_defaults(func=_train)
    p = subparsers.add_parser("export", help="export a trained BlazeGaze run to TF.js + model card")
    _add_common(p)
    p.add_argument("--out", help="output directory (default: export.out_dir of the config)")
    p.set_defaults(func=_export)
    p = subparsers.add_parser("eval", help="evaluate BlazeGaze and the baselines on held-out subjects")
    _add_common(p)
    p.set_defaults(func=_eval)
    p = subparsers.add_parser(
        "response-map", help="measure an exported model's mean response on unseen synthetic faces; its inverse "
                             "goes into the card (output_correction.response_map) with --write-card")
    from .response_map import add_arguments

    add_arguments(p)
    p.set_defaults(func=_response_map)
    p = subparsers.add_parser(
        "eval-compare", help="one table of several `eval` results (e.g. subject split vs identity held out)")
    p.add_argument("runs", nargs="+", metavar="NAME=RESULTS_JSON",
                   help="a name and the results.json an `eval` wrote (OUT/eval/results.json)")
    p.add_argument("--out", help="also write the table (markdown) to this file")
    p.set_defaults(func=_eval_compare)
    p = subparsers.add_parser(
        "convert-dataset",
        help="preprocess a real gaze dataset (published layout) into training shards, as inference does")
    p.add_argument("dataset", choices=["mpiifacegaze", "gazecapture", "eyediap", "eyeofthetyper",
                                       "webeyetrack-recordings"])
    p.add_argument("root", help="the dataset's root folder (webeyetrack-recordings: the study server's "
                                "dataset export, a .zip or its unpacked folder)")
    p.add_argument("--out", required=True, help="output shard directory")
    p.add_argument("--limit", type=int, default=0, help="stop after this many frames (0 = all)")
    p.add_argument("--shard-size", type=int, default=1000)
    p.set_defaults(func=_convert)


def _config(args):
    import yaml

    from webeyetrack.cli import CLIError

    from .config import load_config

    overrides: dict = {}
    for item in args.set:
        if "=" not in item:
            raise CLIError(f"--set needs KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        node = overrides
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = yaml.safe_load(value)
    try:
        return load_config(args.config, overrides)
    except (ValueError, FileNotFoundError) as exc:
        raise CLIError(str(exc)) from exc


def _train(args) -> int:
    from webeyetrack.cli import CLIError

    from .data import ShardFormatError

    cfg = _config(args)
    try:
        from .maml import train_stage2
        from .stage1 import Prepared, load_stage1, train_stage1

        prep = Prepared(cfg)
        print(f"data: {json.dumps(prep.summary()['frames'])} frames; "
              f"subjects train/val/test = {len(prep.split['train'])}/{len(prep.split['val'])}/{len(prep.split['test'])}")
        cfg.out_path.mkdir(parents=True, exist_ok=True)
        (cfg.out_path / "config.json").write_text(json.dumps(cfg.to_dict(), indent=2))
        if args.stage in ("all", "1"):
            train_stage1(cfg, prep, resume=not args.fresh)
        if args.stage in ("all", "2"):
            models = load_stage1(cfg)
            s2 = train_stage2(cfg, prep, models)
            print(f"stage 2 chosen: {s2['chosen']}")
    except (ShardFormatError, FileNotFoundError, ValueError) as exc:
        raise CLIError(str(exc)) from exc
    return 0


def _response_map(args) -> int:
    from webeyetrack.cli import CLIError

    from .response_map import run

    try:
        return run(args)
    except (FileNotFoundError, ValueError) as exc:
        raise CLIError(str(exc)) from exc


def _export(args) -> int:
    from webeyetrack.cli import CLIError

    from .export import export_run

    cfg = _config(args)
    try:
        out = export_run(cfg, out_dir=args.out)
    except FileNotFoundError as exc:
        raise CLIError(str(exc)) from exc
    print(f"exported to {out}")
    return 0


def _eval(args) -> int:
    from webeyetrack.cli import CLIError

    from .data import ShardFormatError
    from .evaluate import eval_dir, format_table, run_eval

    cfg = _config(args)
    try:
        res = run_eval(cfg)
    except (ShardFormatError, FileNotFoundError, ValueError) as exc:
        raise CLIError(str(exc)) from exc
    print(format_table(res))
    print(f"reports in {eval_dir(cfg)} (results.json, table.md, per_subject.csv, errors_vs_k.png)")
    return 0


def _eval_compare(args) -> int:
    import json
    from pathlib import Path

    from webeyetrack.cli import CLIError

    from .evaluate import compare_splits

    runs = {}
    for item in args.runs:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise CLIError(f"expected NAME=RESULTS_JSON, got {item!r}")
        p = Path(path)
        if not p.is_file():
            raise CLIError(f"{p}: no such results file (run `webeyetrack eval` first)")
        runs[name] = json.loads(p.read_text())
    table = compare_splits(runs)
    print(table)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(table + "\n")
    return 0


def _convert(args) -> int:
    from pathlib import Path

    from webeyetrack.cli import CLIError

    from ..datasets import eye_of_the_typer, eyediap, gazecapture, mpiifacegaze, webeyetrack_recordings
    from ..datasets.common import convert_to_shards, read_frame

    loaders = {"mpiifacegaze": mpiifacegaze.load, "gazecapture": gazecapture.load, "eyediap": eyediap.load,
               "eyeofthetyper": eye_of_the_typer.load}
    stats = None
    reader = read_frame
    if args.dataset == "webeyetrack-recordings":
        stats = webeyetrack_recordings.MatchStats()
        reader = webeyetrack_recordings.SequentialFrames()
        samples = webeyetrack_recordings.load(args.root, stats)
    else:
        samples = loaders[args.dataset](args.root)
    try:
        res = convert_to_shards(samples, args.out, shard_size=args.shard_size, limit=args.limit, frame_reader=reader)
    except (FileNotFoundError, ValueError) as exc:
        raise CLIError(str(exc)) from exc
    finally:
        if stats is not None:
            reader.close()
    print(f"wrote {res['written']} frames to {args.out}; dropped {res['dropped']}")
    if stats is not None:
        (Path(args.out) / "recordings_match.json").write_text(json.dumps(stats.as_dict(), indent=2))
        print(f"video frames: {stats.decoded} decoded, {stats.matched} matched to a frames.csv row with a target; "
              f"skipped {stats.no_row} without a row within half a frame, {stats.row_taken} whose row a closer "
              f"frame took, {stats.no_target} without a target (in {Path(args.out) / 'recordings_match.json'})")
    return 0
