"""Benchmark: split 1,000,000 generated instructions (compact features) and print time and peak memory.

    PYTHONPATH=$PWD python benchmarks/bench_split.py [--n 1000000] [--ceiling 0.6] [--measure nn-jaccard]
    PYTHONPATH=$PWD python benchmarks/bench_split.py --pipeline 100000   # end to end on JSON Lines files
    PYTHONPATH=$PWD python benchmarks/bench_split.py --alfred            # real text: 198k ALFRED sentences

What is measured: ``split_features`` — leakage units, iterative stratification, exact sizes, refinement, the
overlap measures of every split and the ``--max-overlap`` pass — on features generated directly (label ids, link
digests, word-id sets), as ``tage split`` builds them while streaming a corpus. Generating a million pydantic
``Instruction`` objects, and reading/writing JSON Lines, are not part of the figure (the pipeline streams them and
never holds them). Peak RSS is the whole process's (generation included), from ``getrusage``.

The generated corpus imitates household instructions: 1–4 tasks of 16 types with a skewed frequency, each
rendered from a verb, optional adjective, one of 5,000 objects and one of 400 places; a third of the
instructions come in "trials" of 4–9 that must stay together, and about 2 % repeat an earlier text exactly.
"""

from __future__ import annotations

import argparse
import os
import random
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tage_data.splitting import FeatureBuilder, parse_split_spec, split_features  # noqa: E402
from tage_data.splitting.features import link_digest  # noqa: E402

TASK_TYPES = ["Motion", "Rotation", "Picking", "Placing", "Bringing", "Searching", "Opening", "Following",
              "Being_located", "Being_in_category", "Changing_operational_state", "Giving", "Checking_state",
              "Cutting", "Pushing", "Inspecting"]
TASK_WEIGHTS = [30, 22, 20, 18, 10, 4, 4, 4, 4, 3.5, 3.3, 2.8, 2.3, 1.7, 1.7, 1.2]


def generate(n: int, seed: int):
    rng = random.Random(seed)
    b = FeatureBuilder()
    label = {t: b.label_id(f"task:{t}") for t in TASK_TYPES}
    single, multi = b.label_id("tasks:single"), b.label_id("tasks:multi")
    # word ids: 0–49 function words, 50–249 verbs (per task type), 250–349 adjectives, objects, places
    n_fn, verbs, adjs, objs, places = 50, 50, 250, 350, 5350
    zipf_obj = [1 / (r + 1) for r in range(5000)]
    cum_obj = list(_accumulate(zipf_obj))
    cum_place = list(_accumulate([1 / (r + 1) for r in range(400)]))
    texts: list[tuple[int, ...]] = []
    trial, left_in_trial = 0, 0
    for i in range(n):
        if texts and rng.random() < 0.02:  # an exact repeat of an earlier instruction
            seq = texts[rng.randrange(len(texts))]
            types = None
        else:
            k = rng.choices((1, 2, 3, 4), (68, 22, 7, 3))[0]
            types = rng.choices(TASK_TYPES, TASK_WEIGHTS, k=k)
            seq_l: list[int] = []
            for t in types:
                seq_l.append(verbs + TASK_TYPES.index(t) * 12 + rng.randrange(12))
                seq_l.append(rng.randrange(n_fn))
                if rng.random() < 0.4:
                    seq_l.append(adjs + rng.randrange(100))
                seq_l.append(objs + rng.choices(range(5000), cum_weights=cum_obj)[0])
                if rng.random() < 0.6:
                    seq_l.append(rng.randrange(n_fn))
                    seq_l.append(places + rng.choices(range(400), cum_weights=cum_place)[0])
                seq_l.append(rng.randrange(n_fn))
            seq = tuple(seq_l)
            if len(texts) < 200_000:
                texts.append(seq)
        if types is None:  # repeats carry the labels of a fresh draw of their own kind; good enough here
            types = rng.choices(TASK_TYPES, TASK_WEIGHTS, k=1)
        labels = tuple(sorted({label[t] for t in types} | {single if len(types) == 1 else multi}))
        links = [link_digest("text|" + " ".join(map(str, seq)))]
        if left_in_trial == 0 and rng.random() < 0.06:
            trial, left_in_trial = trial + 1, rng.randint(4, 9)
        if left_in_trial:
            links.append(link_digest(f"group|bench|trial={trial}"))
            left_in_trial -= 1
        b.add_compact(labels, tuple(links), tuple(sorted(set(seq))))
    return b, places + 400  # the size of the word-id space used above


def _accumulate(xs):
    total = 0.0
    for x in xs:
        total += x
        yield total


def pipeline(n: int, seed: int) -> None:
    """End to end on files: write n generated instructions as a corpus, then `split_corpus` it (read twice,
    written once). Shows what the data model and JSON cost on top of the splitter."""
    import tempfile

    from tage_data.corpus import write_corpus
    from tage_data.model import Instruction, Provenance, Span, Task
    from tage_data.splitting import SplitOptions, split_corpus

    rng = random.Random(seed)
    objects = [f"object{i}" for i in range(5000)]
    places = [f"place{i}" for i in range(400)]
    verbs = {t: [f"{t.lower()}{v}" for v in range(12)] for t in TASK_TYPES}
    fn = ["the", "to", "a", "on", "in", "of", "and", "up", "from", "near"]

    def instructions():
        for i in range(n):
            types = rng.choices(TASK_TYPES, TASK_WEIGHTS, k=rng.choices((1, 2, 3), (68, 22, 10))[0])
            tokens, tasks = [], []
            for t in types:
                tasks.append(Task(span=Span(start=len(tokens), end=len(tokens)), type=t))
                tokens += [rng.choice(verbs[t]), rng.choice(fn), rng.choice(objects), rng.choice(fn),
                           rng.choice(places)]
            extra = {"trial": f"T{i // 7}"} if i % 3 == 0 else {}
            yield Instruction(id=f"bench/{i:07d}", text=" ".join(tokens), tokens=tuple(tokens), tasks=tuple(tasks),
                              provenance=Provenance(corpus="bench", extra=extra))

    with tempfile.TemporaryDirectory(prefix="bench-split-") as tmp:
        corpus, out = Path(tmp) / "corpus", Path(tmp) / "out"
        t0 = time.perf_counter()
        write_corpus(corpus, instructions(), name="bench")
        t1, c1 = time.perf_counter(), time.process_time()
        report = split_corpus(corpus, out, SplitOptions(spec=parse_split_spec("0.6,0.1,0.3"), seed=seed,
                                                        ceilings={"test": 0.6}))
        t2, c2 = time.perf_counter(), time.process_time()
    d = report["largest_deviation"]["task_types_min_50"]
    print(f"pipeline: wrote {n:,} instructions in {t1 - t0:.1f} s; split_corpus (read, split, write) "
          f"{t2 - t1:.1f} s wall, {c2 - c1:.1f} s CPU; peak RSS {peak_rss_mib():,.0f} MiB; largest deviation "
          f"{d['of_split']['deviation_pp']:.3f} / {d['of_label']['deviation_pp']:.3f} pp")


def alfred(ceiling: float, seed: int, text_min_words: int) -> None:
    """Real text: every ALFRED sentence (task_desc and high_descs of all 25,728 annotations, ../shared), each
    trial one leakage group, ALFRED's task_type as the label to balance. Features built straight from the
    JSON (no pydantic); skipped when ../shared is absent."""
    import json

    path = Path(__file__).resolve().parents[1] / ".." / "shared" / "corpora" / "alfred" / "annotations.jsonl"
    if not path.exists():
        print(f"skipped: {path} is absent")
        return
    from tage_data.splitting.features import normalised_words

    t0 = time.perf_counter()
    b = FeatureBuilder()
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            trial = json.loads(line)
            labels = (b.label_id(f"alfred:{trial['task_type'] or 'unknown (test split)'}"),)
            group = link_digest(f"group|alfred|trial={trial['trial']}")
            for ann in trial["anns"]:
                for text in [ann["task_desc"], *ann["high_descs"]]:
                    words = normalised_words(text.split())
                    text = link_digest("text|" + " ".join(words)) if words else 0
                    links = (text, group) if len(words) >= max(text_min_words, 1) else (group,)
                    b.add_compact(labels, links, b.word_ids(words), text=text)
    features = b.build()
    t1, c1 = time.perf_counter(), time.process_time()
    spec = parse_split_spec("0.6,0.1,0.3")
    timings: dict[str, float] = {}
    r = split_features(features, spec.names, spec.counts_for(len(features)), seed=seed,
                       ceilings={"test": ceiling}, timings=timings).report
    t2, c2 = time.perf_counter(), time.process_time()
    print(f"ALFRED: {len(features):,} sentences, {features.word_count:,} word types, read in {t1 - t0:.1f} s; "
          f"split in {t2 - t1:.1f} s wall, {c2 - c1:.1f} s CPU; peak RSS {peak_rss_mib():,.0f} MiB")
    print("stages:", ", ".join(f"{stage} {sec:.1f} s" for stage, sec in timings.items()))
    _print_report(r)


def _print_report(r: dict) -> None:
    print("sizes:", ", ".join(f"{s['split']} {s['instructions']:,} (target {s['target']:,})" for s in r["splits"]))
    for kind in ("of_split", "of_label"):
        d = r["largest_deviation"]["all_labels"][kind]
        print(f"largest label deviation ({kind.replace('_', ' ')}): {d['deviation_pp']:.3f} pp "
              f"({d['label']} in {d['split']})")
    leak = r["leakage"]
    print(f"units {leak['units']:,} ({leak['units_of_several_instructions']:,} of several, largest "
          f"{leak['largest_unit']:,}); straddling links {leak['straddling_links']}; identical texts in several "
          f"splits {leak['identical_texts_in_several_splits']:,}")
    for o in r["overlap"]["splits"]:
        print(f"  {o['split']}: nn-jaccard {o['nn_jaccard']:.3f} ± {o['nn_jaccard_error_95']:.3f} (standard error "
              f"{o['nn_jaccard_se']:.4f}, over {o['nn_jaccard_over']:,}), type-coverage {o['type_coverage']:.3f}, "
              f"token-coverage {o['token_coverage']:.3f}")
    for c in r["overlap"]["ceilings"]:
        print(f"ceiling {c['measure']} {c['split']} ≤ {c['ceiling']}: {'met' if c['met'] else 'MISSED'} "
              f"({c['before']:.3f} → {c['after']:.3f}, {c['swaps']} swaps)")


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux reports KiB


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ceiling", type=float, default=0.6)
    ap.add_argument("--measure", default="nn-jaccard")
    ap.add_argument("--pipeline", type=int, metavar="N", help="instead: end to end on a corpus of N instructions")
    ap.add_argument("--alfred", action="store_true", help="instead: every ALFRED sentence from ../shared")
    ap.add_argument("--text-min-words", type=int, default=1, help="with --alfred: as tage split --text-min-words")
    args = ap.parse_args()
    if args.alfred:
        alfred(args.ceiling, args.seed, args.text_min_words)
        return
    if args.pipeline:
        pipeline(args.pipeline, args.seed)
        return

    t0 = time.perf_counter()
    builder, word_count = generate(args.n, args.seed)
    features = builder.build()
    features.word_count = word_count
    t1 = time.perf_counter()
    print(f"generated {len(features):,} instructions' features in {t1 - t0:.1f} s; peak RSS so far "
          f"{peak_rss_mib():,.0f} MiB")
    spec = parse_split_spec("0.6,0.1,0.3")
    t2, c2 = time.perf_counter(), time.process_time()
    timings: dict[str, float] = {}
    result = split_features(features, spec.names, spec.counts_for(len(features)), seed=args.seed,
                            ceilings={"test": args.ceiling}, measure=args.measure, timings=timings)
    t3, c3 = time.perf_counter(), time.process_time()
    print("stages:", ", ".join(f"{stage} {sec:.1f} s" for stage, sec in timings.items()))
    r = result.report
    print(f"split in {t3 - t2:.1f} s wall, {c3 - c2:.1f} s CPU; peak RSS {peak_rss_mib():,.0f} MiB (whole process)")
    print("sizes:", ", ".join(f"{s['split']} {s['instructions']:,} (target {s['target']:,})" for s in r["splits"]))
    for kind in ("of_split", "of_label"):
        d = r["largest_deviation"]["task_types_min_50"][kind]
        print(f"largest task-type deviation ({kind.replace('_', ' ')}): {d['deviation_pp']:.3f} pp "
              f"({d['label']} in {d['split']})")
    leak = r["leakage"]
    print(f"units {leak['units']:,} ({leak['units_of_several_instructions']:,} of several); straddling links "
          f"{leak['straddling_links']}; refine swaps {r['stratification']['refine_swaps']}")
    for o in r["overlap"]["splits"]:
        print(f"  {o['split']}: nn-jaccard {o['nn_jaccard']:.3f} ± {o['nn_jaccard_error_95']:.3f} (Hoeffding 95 %; "
              f"standard error {o['nn_jaccard_se']:.4f}; over {o['nn_jaccard_over']:,}), type-coverage {o['type_coverage']:.3f}, "
              f"token-coverage {o['token_coverage']:.3f}")
    for c in r["overlap"]["ceilings"]:
        print(f"ceiling {c['measure']} {c['split']} ≤ {c['ceiling']}: {'met' if c['met'] else 'MISSED'} "
              f"({c['before']:.3f} → {c['after']:.3f}, {c['swaps']} swaps)")
    # the splitter is single-threaded: its CPU time is what it costs; wall time also counts other processes
    load = os.getloadavg()[0]
    ok = c3 - c2 < 60 and peak_rss_mib() < 2048
    print("PASS" if ok else "FAIL", f"(target: split under 60 s of CPU, peak RSS under 2 GiB; wall {t3 - t2:.1f} s "
          f"with load average {load:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
