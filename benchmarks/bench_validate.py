"""Parse + validate throughput of the canonical format on a generated corpus, and memory vs corpus size.

    python benchmarks/bench_validate.py [N]        (default N = 100,000)

Runs each size in a fresh subprocess so peak RSS is that run's own. Target: >= 50,000 instructions/s on one
core, with peak memory flat in corpus size.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def child(path: str, mode: str) -> None:
    import resource

    from tage_data.validator import ValidationOptions, ValidationSummary, validate_paths

    summary = ValidationSummary()
    options = ValidationOptions(cross_checks=not mode.endswith("no-cross"))
    t = time.perf_counter()
    findings = sum(1 for _ in validate_paths([path], options, summary=summary))
    dt = time.perf_counter() - t
    print(json.dumps({"mode": mode, "instructions": summary.instructions, "seconds": dt, "findings": findings,
                      "per_second": summary.instructions / dt,
                      "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))


def main() -> None:
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        return child(sys.argv[2], sys.argv[3])
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    sys.path.insert(0, str(HERE))
    from generate import generate
    from tage_data.corpus import write_jsonl
    from tage_data.exports.release import export_release

    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for size in (n // 10, n):
            p = Path(tmp) / f"gen-{size}.jsonl"
            write_jsonl(p, generate(size))
            out = subprocess.run([sys.executable, __file__, "--child", str(p), "jsonl"], capture_output=True, text=True, check=True)
            rows.append(json.loads(out.stdout))
        out = subprocess.run([sys.executable, __file__, "--child", str(p), "jsonl-no-cross"], capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout))
        csv_dir = Path(tmp) / "csv"
        export_release(generate(n // 10), csv_dir)
        out = subprocess.run([sys.executable, __file__, "--child", str(csv_dir), "release-csv"], capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout))
    print(f"{'format':<15} {'instructions':>12} {'seconds':>8} {'instr/s':>10} {'peak RSS MiB':>13}")
    for r in rows:
        print(f"{r['mode']:<15} {r['instructions']:>12,} {r['seconds']:>8.2f} {r['per_second']:>10,.0f} {r['peak_rss_mib']:>13.1f}")
    small, big, flat = rows[0], rows[1], rows[2]
    print(f"memory growth for 10x the instructions: {big['peak_rss_mib'] / small['peak_rss_mib']:.2f}x "
          f"(+{big['peak_rss_mib'] - small['peak_rss_mib']:.1f} MiB: the duplicate/leakage hash index, ~{(big['peak_rss_mib'] - small['peak_rss_mib']) * 1024 * 1024 / (big['instructions'] - small['instructions']):.0f} B per instruction)")
    print(f"without cross-instruction checks (--no-cross), peak RSS at {big['instructions']:,}: {flat['peak_rss_mib']:.1f} MiB "
          f"vs {small['peak_rss_mib']:.1f} MiB at {small['instructions']:,} with them")
    for label, r in (("streaming, flat memory (--no-cross)", flat), ("with cross-instruction checks", big)):
        verdict = "met" if r["per_second"] >= 50_000 else "NOT met"
        print(f"target >= 50,000 instructions/s, {label}: {verdict} ({r['per_second']:,.0f}/s)")
    print(f"(load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
