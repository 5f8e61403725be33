"""What the simulated robot executes of the phrasings people type (textop.eval.executed), next to its reference.

For each seed, one scripted lock-step run types every phrasing of the file in turn (``--seconds`` each, a
``stand`` of ``--gap`` between), with the runtime's default controller unless ``--controller`` says otherwise;
each command is judged on the recorded robot and on the reference with the vocabulary benchmark's judges
(textop.eval.behaviour). Per behaviour: robot %, reference %, falls, robot travel during stationary commands
(median / max, m) and the held wrist height of gestures, robot minus reference (median, m).

Run: .venv/bin/python bench/robot.py --vocabulary bench/vocabulary.tsv [--seeds 3] [--controller auto|hybrid|...]
         [--gap 3] [--seconds 5] [--jobs 2] [--out results.json]
     .venv/bin/python bench/robot.py --vocabulary bench/vocabulary_heldout.tsv --controller hybrid,tracker,wbt --rank
Seeds run in parallel processes (--jobs); a run of the 207-phrasing file takes ~1.5 min of one core per seed.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np


def one_seed(args: tuple) -> tuple[list[dict], dict]:
    path, seed, controller, seconds, gap, model, policy = args
    logging.basicConfig(level=logging.ERROR)
    from textop.eval.behaviour import read_vocabulary
    from textop.eval.executed import as_dicts, run_script

    results, summary = run_script(read_vocabulary(path), seed=seed, controller=controller, seconds=seconds, gap=gap,
                                  model=model, policy=policy)  # fmt: skip
    return as_dicts(results), {k: summary[k] for k in ("controller", "wall_s", "falls")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vocabulary", required=True, metavar="FILE", help="behaviour<TAB>phrase file")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1, one scripted run each")
    ap.add_argument("--controller", default="auto",
                    help="auto (the runtime's default) | hybrid | tracker | wbt, or a comma list run one after another")
    ap.add_argument("--rank", action="store_true",
                    help="write each controller's executed share into the ranking --controller auto reads "
                         "(textop/assets/controllers/ranking.json; use phrasings no knob was tuned on)")  # fmt: skip
    ap.add_argument("--policy", default=None, help="a controller file (as textop run --policy)")
    ap.add_argument("--model", default=None, help="generator model.pt (default: the bundled one)")
    ap.add_argument("--seconds", type=float, default=5.0, help="how long each phrasing is held")
    ap.add_argument("--gap", type=float, default=3.0, help="seconds of 'stand' between phrasings")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="seeds run in parallel")
    ap.add_argument("--show-failures", type=int, default=4, help="failing phrasings listed per behaviour")
    ap.add_argument("--out", default=None, help="write every judged command and the table as JSON")
    args = ap.parse_args()
    from textop.eval.behaviour import read_vocabulary

    rows = read_vocabulary(args.vocabulary)  # a bad file fails here, before any run starts
    names = [n.strip() for n in args.controller.split(",") if n.strip()]
    out, tables = {}, {}
    for name in names:
        doc = bench(args, rows, name)
        out[doc["controller"]] = doc
        tables[doc["controller"]] = doc["table"]
    if args.rank:
        from textop.runtime.controller import write_executed_ranking

        path = write_executed_ranking(tables, "python " + " ".join(sys.argv), args.vocabulary, args.seeds)
        print(f"ranking -> {path}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out if len(out) > 1 else next(iter(out.values())), f, indent=1)


def bench(args, rows, controller_name: str) -> dict:
    """One controller's runs (seeds in parallel), printed; the JSON document of --out."""
    from dataclasses import asdict

    from textop.eval.behaviour import RULES
    from textop.eval.executed import Executed, format_table, table

    t0 = time.perf_counter()
    jobs = [(args.vocabulary, s, controller_name, args.seconds, args.gap, args.model, args.policy)
            for s in range(args.seeds)]  # fmt: skip
    with ProcessPoolExecutor(max_workers=max(1, args.jobs), mp_context=get_context("spawn")) as pool:
        done = list(pool.map(one_seed, jobs))
    results = [Executed(**d) for ds, _ in done for d in ds]
    controller = done[0][1]["controller"]
    print(f"{args.vocabulary}: {len(rows)} phrasings x {args.seeds} seeds, controller {controller} "
          f"(--controller {controller_name}), {args.seconds:g} s each after {args.gap:g} s of stand; "
          f"{time.perf_counter() - t0:.0f} s wall, load average {os.getloadavg()[0]:.2f}")  # fmt: skip
    summary = table(results)
    print(format_table(summary))
    falls = [(seed, f) for seed, (_, run) in enumerate(done) for f in run["falls"]]
    print(f"  falls in the whole run (the stands between included): {len(falls)}"
          + "".join(f"\n    seed {seed} at {f['time']:.1f} s under {f['text']!r}" for seed, f in falls))  # fmt: skip
    for behaviour in summary:
        if behaviour == "all":
            continue
        failed = sorted({f"{r.phrase!r}{' (fell)' if r.fell else ''}" for r in results
                         if r.behaviour == behaviour and not r.robot})  # fmt: skip
        if failed:
            more = " ..." if len(failed) > args.show_failures else ""
            print(f"  {behaviour} ({RULES[behaviour]}); robot failed: {'; '.join(failed[: args.show_failures])}{more}")
    from textop.eval.behaviour import taught_phrasings

    grammar, tuned = taught_phrasings(args.vocabulary, rows)
    for name, keep in (("taught (in the paraphrase grammar, or in a file the knobs were tuned on)", True),
                       ("unseen", False)):  # fmt: skip
        rs = [r for r in results if (r.phrase in grammar or r.phrase in tuned) == keep]
        if rs:
            print(f"  {name}: {len(rs) // args.seeds} phrasings, robot {np.mean([r.robot for r in rs]):.1%}, "
                  f"reference {np.mean([r.reference for r in rs]):.1%}")  # fmt: skip
    return {"vocabulary": args.vocabulary, "seeds": args.seeds, "controller": controller, "seconds": args.seconds,
            "gap": args.gap, "table": summary, "falls": [dict(seed=seed, **f) for seed, f in falls],
            "commands": [asdict(r) for r in results]}  # fmt: skip


if __name__ == "__main__":
    main()
