"""Time and peak memory of `tage import alfred` on ALFRED's annotations.jsonl (../shared/corpora/alfred).

Wall time depends on what else the machine runs; CPU time (user + system) much less. Each run is a fresh process importing 1/4, 1/2 and all of the trials, so the peak RSS figures show how
memory grows with the input (flat apart from one 16-byte digest and count per distinct sentence), against
the footprint of the imports alone. Run:  PYTHONPATH=$PWD python benchmarks/bench_alfred_import.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCE = REPO / ".." / "shared" / "corpora" / "alfred" / "annotations.jsonl"

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
import spacy  # noqa: F401  (counted in the imports' footprint)
from tage_data.converters.alfred import import_alfred
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
src, out = Path(sys.argv[1]), Path(sys.argv[2])
u0 = resource.getrusage(resource.RUSAGE_SELF)
t = time.perf_counter()
r = import_alfred(src, out)
dt = time.perf_counter() - t
u1 = resource.getrusage(resource.RUSAGE_SELF)
peak = u1.ru_maxrss
cpu = (u1.ru_utime + u1.ru_stime) - (u0.ru_utime + u0.ru_stime)
print(json.dumps({"seconds": dt, "cpu": cpu, "peak_mib": peak / 1024, "imports_mib": base / 1024, "trials": r.trials,
                  "sentences": r.sentences, "written": r.written}))
"""


def run(src: Path, out: Path) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, str(src), str(out)], capture_output=True, text=True,
                          cwd=REPO, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    if proc.returncode:
        sys.exit(proc.stderr)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    if not SOURCE.exists():
        print(f"skipped: {SOURCE} is absent")
        return
    lines = SOURCE.read_text(encoding="utf-8").splitlines(keepends=True)
    print(f"tage import alfred on {SOURCE.resolve()} ({len(lines)} trials)")
    print(f"{'trials':>7} {'sentences':>10} {'written':>8} {'wall s':>7} {'CPU s':>6} {'peak RSS MiB':>13} "
          f"{'imports MiB':>12}")
    with tempfile.TemporaryDirectory() as tmp:
        for frac in (4, 2, 1):
            part = Path(tmp) / f"part{frac}.jsonl"
            part.write_text("".join(lines[: len(lines) // frac]), encoding="utf-8")
            r = run(part, Path(tmp) / f"out{frac}")
            print(f"{r['trials']:>7} {r['sentences']:>10} {r['written']:>8} {r['seconds']:>7.1f} {r['cpu']:>6.1f} "
                  f"{r['peak_mib']:>13.0f} {r['imports_mib']:>12.0f}")
    check_chunk_cache(lines)


def check_chunk_cache(lines: list[str]) -> None:
    """The chunk cache must give exactly spaCy's whole-sentence tokens on every distinct sentence."""
    import time

    from tage_data.converters.alfred import ChunkCachedTokenizer, english_tokenizer, tokens_of

    texts = list(dict.fromkeys(" ".join(s.split()) for line in lines for a in json.loads(line)["anns"]
                               for s in [a["task_desc"], *a["high_descs"]] if s.split()))
    tok = english_tokenizer()
    t = time.perf_counter()
    whole = [tokens_of(d) for d in tok.pipe(texts, batch_size=2000)]
    t_whole = time.perf_counter() - t
    cached = ChunkCachedTokenizer(tok)
    t = time.perf_counter()
    by_chunk = [x for i in range(0, len(texts), 2000) for x in cached.tokenize_many(texts[i : i + 2000])]
    t_chunk = time.perf_counter() - t
    differ = sum(a != b for a, b in zip(whole, by_chunk))
    print(f"tokenizing {len(texts)} distinct sentences: tokenizer.pipe {t_whole:.1f} s, chunk cache {t_chunk:.1f} s "
          f"({len(cached.cache)} distinct chunks); sentences whose tokens differ: {differ}")


if __name__ == "__main__":
    main()
