"""Split names and sizes from the command line: ``0.6,0.1,0.3``, ``1180,182,580`` or ``train=0.6,dev=0.1,test=0.3``."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ..errors import TageError
from ..text import comma_list, strict_comma_list

DEFAULT_NAMES = {1: ("all",), 2: ("train", "test"), 3: ("train", "dev", "test")}
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class SplitSpec:
    """What the user asked for: names and either ratios or counts (exactly one of them)."""

    names: tuple[str, ...]
    ratios: tuple[float, ...] | None = None
    counts: tuple[int, ...] | None = None

    def counts_for(self, total: int) -> tuple[int, ...]:
        """Target sizes for a corpus of ``total`` instructions (largest remainder: they sum to ``total``)."""
        if self.counts is not None:
            if sum(self.counts) != total:
                raise TageError(f"the counts {','.join(map(str, self.counts))} add up to {sum(self.counts)}, "
                                f"but the corpus has {total} instructions",
                                fix="give counts that add up to the corpus size, or ratios such as 0.6,0.1,0.3")
            return self.counts
        assert self.ratios is not None
        exact = [r * total for r in self.ratios]
        counts = [math.floor(x) for x in exact]
        # hand out what flooring lost to the largest remainders; ties go to the earlier split
        order = sorted(range(len(exact)), key=lambda j: (-(exact[j] - counts[j]), j))
        for j in order[: total - sum(counts)]:
            counts[j] += 1
        return tuple(counts)

    def describe(self) -> str:
        values = self.counts if self.counts is not None else self.ratios
        return ",".join(f"{n}={v:g}" for n, v in zip(self.names, values))


def parse_split_spec(ratios: str, names: str | None = None) -> SplitSpec:
    """Read ``--ratios`` (and ``--names``). Values written as integers are counts; anything else is a ratio."""
    if not ratios.strip():
        raise TageError("--ratios is empty", fix="give ratios such as 0.6,0.1,0.3 or counts such as 1180,182,580")
    parts = strict_comma_list(ratios, "--ratios")  # a blank item would shift the values onto other names
    inline = [p.partition("=")[0].strip() if "=" in p else None for p in parts]
    values = [p.partition("=")[2].strip() if "=" in p else p for p in parts]
    if any(inline) and not all(inline):
        raise TageError(f"--ratios {ratios!r} names some splits but not others",
                        fix="name all of them (train=0.6,dev=0.1,test=0.3) or none (0.6,0.1,0.3 with --names)")
    if all(inline):
        if names:
            raise TageError("splits are named twice, in --ratios and in --names", fix="drop --names")
        split_names = tuple(inline)  # type: ignore[arg-type]
    elif names:
        split_names = strict_comma_list(names, "--names")
        if len(split_names) != len(values):
            raise TageError(f"--names gives {len(split_names)} names for {len(values)} values in --ratios",
                            fix="give one name per ratio, in the same order")
    elif len(values) in DEFAULT_NAMES:
        split_names = DEFAULT_NAMES[len(values)]
    else:
        raise TageError(f"{len(values)} splits need names", fix="add --names a,b,c,… or write --ratios a=0.5,b=0.3,…")
    for n in split_names:
        if not _NAME.match(n) or n == "instructions":
            raise TageError(f"{n!r} cannot name a split (it becomes a file name)",
                            fix="use letters, digits, '_', '-' or '.', e.g. train, dev, test")
    if len(set(split_names)) != len(split_names):
        raise TageError(f"split names repeat: {','.join(split_names)}", fix="give each split its own name")

    def number(v: str) -> float:
        try:
            x = float(v)
        except ValueError:
            raise TageError(f"{v!r} in --ratios is not a number",
                            fix="give ratios such as 0.6,0.1,0.3 or counts such as 1180,182,580") from None
        if not math.isfinite(x) or x < 0:
            raise TageError(f"{v!r} in --ratios is negative or not finite", fix="give non-negative values")
        return x

    nums = [number(v) for v in values]
    if all(re.fullmatch(r"\d+", v) for v in values) and sum(nums) > 1:
        return SplitSpec(split_names, counts=tuple(int(v) for v in values))
    total = sum(nums)
    if abs(total - 1.0) > 1e-6:
        raise TageError(f"the ratios {ratios} add up to {total:g}, not 1",
                        fix="make them add up to 1 (0.6,0.1,0.3), or give whole-number counts")
    return SplitSpec(split_names, ratios=tuple(nums))


def parse_ceilings(values: list[str] | None, names: tuple[str, ...]) -> dict[str, float]:
    """``--max-overlap test=0.6`` (repeatable, or comma-separated) → {"test": 0.6}."""
    out: dict[str, float] = {}
    for part in comma_list(values):
        name, eq, number = part.partition("=")
        name = name.strip()
        if not eq:
            raise TageError(f"--max-overlap {part!r} has no '='", fix="write it as SPLIT=CEILING, e.g. test=0.6")
        if name not in names:
            raise TageError(f"--max-overlap names {name!r}, which is not a split ({', '.join(names)})",
                            fix="use one of the names given to --ratios/--names")
        try:
            x = float(number)
        except ValueError:
            raise TageError(f"--max-overlap {part!r}: {number!r} is not a number",
                            fix="give a share between 0 and 1, e.g. test=0.6") from None
        if not 0 <= x <= 1:
            raise TageError(f"--max-overlap {part!r}: the ceiling must lie between 0 and 1",
                            fix="give a share, e.g. test=0.6")
        out[name] = x
    return out
