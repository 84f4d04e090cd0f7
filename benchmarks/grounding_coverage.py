"""Coverage of a detector vocabulary on the tagE release: `python benchmarks/grounding_coverage.py [VOCAB]`.

Imports ../shared/corpora/tage-release into a temporary folder, regrounds it against VOCAB (default
alfred-objects) and prints: arguments grounded, the share of the release's own groundings (tage-release@1)
that the new layer keeps, the same share over only the old classes that have a counterpart, the evidence
used, the instructions marked for review, and the time taken.
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from tage_data.inventory import load_vocabulary
from tage_data.regrounding import ground_corpus
from tage_data.converters.release import import_release

RELEASE = Path(__file__).resolve().parents[1] / ".." / "shared" / "corpora" / "tage-release"


def main(vocabulary: str = "alfred-objects") -> None:
    if not (RELEASE / "data").is_dir():
        sys.exit(f"the tagE release is not at {RELEASE}")
    with tempfile.TemporaryDirectory() as tmp:
        imported, out = Path(tmp) / "release", Path(tmp) / "grounded"
        import_release(RELEASE, imported)
        t0 = time.perf_counter()
        r = ground_corpus(imported, vocabulary, out)
        seconds = time.perf_counter() - t0
    vocab = load_vocabulary(vocabulary)
    mapped_old = {old for c in vocab.classes for old in c.maps_from}
    lost_unmappable = sum(n for k, n in r.lost_classes.items() if k not in mapped_old)
    old_mappable = r.old_grounded - lost_unmappable
    print(f"vocabulary                          {r.vocabulary} ({len(vocab.classes)} classes)")
    print(f"instructions                        {r.instructions}")
    print(f"arguments grounded                  {r.grounded} of {r.arguments} ({100 * r.grounded / r.arguments:.1f} %)")
    print(f"release groundings kept             {r.old_grounded_kept} of {r.old_grounded} "
          f"({100 * r.coverage_of_old:.1f} %)")
    print(f"  ... of old classes with a map     {r.old_grounded_kept} of {old_mappable} "
          f"({100 * r.old_grounded_kept / old_mappable:.1f} %)")
    print(f"evidence                            {dict(sorted(r.how.items()))}")
    print(f"instructions marked needs_review    {r.needs_review}")
    kinds = Counter(a.how for o in r.reviews for a in o.problems)
    print(f"  ... their arguments               {dict(kinds)}")
    print(f"old classes without counterpart     {dict(r.lost_classes.most_common(10))}")
    print(f"time (ground only)                  {seconds:.2f} s")


if __name__ == "__main__":
    main(*sys.argv[1:])
