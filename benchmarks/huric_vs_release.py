"""How close `tage import huric` comes to tagE's own annotation: `python benchmarks/huric_vs_release.py`.

About 250 HuRIC 2.1 English commands also occur, word for word, in the tagE release, annotated by the tagE
authors. For each option set this converts ../shared/corpora/huric, pairs every converted command with
its release annotation (same lower-cased tokens; the first release row when there are several) and
prints precision / recall / F1 of

* tasks: (task type, task phrase);
* arguments: (task type, task phrase, argument type, argument phrase), the release scorer's unit;
* argument phrases alone (span convention, whatever the type);
* the release scorer's own F1 without and with grounding (tage_data.scoring), the converted commands read as
  predictions of the release rows: grounding agrees where the type map gives the release's class;

and the conversion time. Nothing here is used by the converter.
"""

from __future__ import annotations

import tempfile
import time
from collections import Counter
from pathlib import Path

from tage_data.converters.huric import HuricOptions, iter_huric, HuricReport
from tage_data.corpus import iter_instructions
from tage_data.converters.release import import_release
from tage_data.scoring import score_instructions

SHARED = Path(__file__).resolve().parents[1] / ".." / "shared" / "corpora"
VARIANTS = {
    "--spans tage": HuricOptions(),
    "--spans tage --resolve-pronouns": HuricOptions(resolve_pronouns=True),
    "--spans huric": HuricOptions(spans="huric"),
}


def units(ins) -> dict[str, Counter]:
    low = [t.lower() for t in ins.tokens]
    phrase = lambda s: " ".join(low[s.start:s.end + 1])  # noqa: E731
    out = {"tasks": Counter(), "arguments": Counter(), "argument phrases": Counter()}
    for t in ins.tasks:
        out["tasks"][(t.type, phrase(t.span))] += 1
        for a in t.arguments:
            out["arguments"][(t.type, phrase(t.span), a.type, phrase(a.span))] += 1
            out["argument phrases"][phrase(a.span)] += 1
    return out


def prf(pred: Counter, gold: Counter) -> tuple[float, float, float]:
    hit = sum((pred & gold).values())
    p = hit / sum(pred.values()) if pred else 0.0
    r = hit / sum(gold.values()) if gold else 0.0
    return p, r, (2 * p * r / (p + r) if p + r else 0.0)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        import_release(SHARED / "tage-release", Path(tmp) / "release")
        release: dict[tuple, object] = {}
        for ins in iter_instructions(Path(tmp) / "release"):
            release.setdefault(tuple(t.lower() for t in ins.tokens), ins)
    for name, options in VARIANTS.items():
        t0 = time.perf_counter()
        converted = list(iter_huric(SHARED / "huric", options, HuricReport()))
        seconds = time.perf_counter() - t0
        pairs = [(c, release[key]) for c in converted if (key := tuple(t.lower() for t in c.tokens)) in release]
        totals = {k: (Counter(), Counter()) for k in ("tasks", "arguments", "argument phrases")}
        for c, r in pairs:
            uc, ur = units(c), units(r)
            for k in totals:
                totals[k][0].update(uc[k])
                totals[k][1].update(ur[k])
        print(f"{name}: {len(pairs)} commands in the release; converted all {len(converted)} in {seconds:.2f} s")
        for k, (pred, gold) in totals.items():
            p, r, f = prf(pred, gold)
            print(f"  {k:<17} P {100 * p:5.1f}  R {100 * r:5.1f}  F1 {100 * f:5.1f}")
        as_predictions = [c.model_copy(update={"id": r.id, "tokens": r.tokens, "text": r.text, "split": r.split})
                          for c, r in pairs]
        scores = score_instructions([r for _, r in pairs], as_predictions)
        print(f"  release scorer    F1 {100 * scores.strict.f1:5.1f}  with grounding {100 * scores.strict_grounded.f1:5.1f}")


if __name__ == "__main__":
    main()
