"""A synthetic corpus generator for benchmarks (random but well-formed instructions; no real sentences)."""

from __future__ import annotations

import random
from collections.abc import Iterator

from tage_data.inventory import load_inventory, load_vocabulary
from tage_data.model import Argument, GroundingLayer, Instruction, Modifier, Span, Status, Task

VERBS = ["take", "put", "bring", "open", "go", "turn", "find", "push", "cut", "check", "follow", "give"]
NOUNS = ["cup", "table", "box", "door", "chair", "sofa", "book", "plate", "bowl", "kitchen", "window", "lamp"]
FILL = ["the", "a", "to", "on", "from", "in", "near", "and", "then", "please", "red", "small"]


def generate(n: int, seed: int = 0) -> Iterator[Instruction]:
    rng = random.Random(seed)
    inv = load_inventory()
    vocab = load_vocabulary("tage-release@1")
    classes = sorted(vocab.class_names)
    for i in range(n):
        n_tasks = rng.choice([1, 1, 1, 2, 2, 3])
        tokens: list[str] = []
        tasks = []
        chunks = []
        for _ in range(n_tasks):
            v = len(tokens)
            tokens.append(rng.choice(VERBS))
            args = []
            for _ in range(rng.randint(1, 3)):
                tokens.append(rng.choice(FILL))
                tokens.append(rng.choice(NOUNS))
                s = len(tokens) - 1
                mods = (Modifier(span=Span(start=s - 1, end=s - 1), type=rng.choice(inv.modifier_types)),) if rng.random() < 0.1 else ()
                args.append(Argument(span=Span(start=s, end=s), type=rng.choice(inv.argument_types), modifiers=mods))
                if rng.random() < 0.6:
                    chunks.append((s, rng.choice(classes)))
            tasks.append(Task(span=Span(start=v, end=v), type=rng.choice(inv.task_types), arguments=tuple(args)))
        tokens.append(f"n{i}")  # real corpora rarely repeat a sentence; without this a tenth would be duplicates
        tags = ["O"] * len(tokens)
        for s, c in chunks:
            tags[s] = f"B-{c}"
        yield Instruction(id=f"gen/{i:07d}", text=" ".join(tokens), tokens=tuple(tokens), tasks=tuple(tasks),
                          grounding=(GroundingLayer(vocabulary=vocab.key, tags=tuple(tags)),),
                          split=rng.choice(["train", "train", "train", "dev", "test"]), status=Status.done)
