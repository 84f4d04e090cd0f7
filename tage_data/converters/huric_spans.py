"""Argument spans in the tagE convention from HuRIC frame elements: the head noun phrase, spatial and attribute
modifiers, and the arguments that sit inside another element (a Source inside a Theme, a partitive's whole, a
relative clause folded into its antecedent's task), each rule driven by the mapping data (huric_mapping)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from ..model import Modifier, Span, Task
from .huric_mapping import LanguageRules, NestedRules
from .huric_xml import FrameElement, Token


@dataclass
class Sentence:
    """The tokens of one command with the language's POS classes, indexed 0-based."""

    tokens: tuple[Token, ...]
    rules: LanguageRules
    index_of: dict[int, int]  # HuRIC token id -> 0-based index

    def pos(self, i: int) -> str:
        return self.tokens[i].pos

    def word(self, i: int) -> str:
        return self.tokens[i].surface.lower()

    def lemma(self, i: int) -> str:
        return self.tokens[i].lemma.lower()

    def is_noun(self, i: int) -> bool:
        return self.pos(i) in self.rules.noun

    def is_pronoun(self, i: int) -> bool:
        return self.word(i) in self.rules.pronouns and (self.pos(i) in self.rules.pronoun_pos or not self.rules.pronoun_pos)

    def is_spatial(self, i: int) -> bool:
        """A spatial word followed by a preposition: "left" in "the left of", "centro" in "centro della"."""
        return (self.word(i) in self.rules.spatial_words and i + 1 < len(self.tokens)
                and self.pos(i + 1) in self.rules.preposition)

    def is_room(self, i: int) -> bool:
        return self.word(i) in self.rules.rooms or self.lemma(i) in self.rules.rooms


@dataclass
class ElementArgument:
    """An argument read from one frame element, before it joins its task."""

    element: FrameElement
    type: str
    span: Span
    head: int
    modifiers: tuple[Modifier, ...] = ()


def element_indices(sent: Sentence, fe: FrameElement) -> list[int]:
    return sorted(sent.index_of[t] for t in fe.token_ids)


def find_head(sent: Sentence, fe: FrameElement, anomalies: Counter) -> int:
    """The 0-based semantic head of an element: HuRIC's own when it lies inside the element, else the head
    noun of the first noun run (its last noun in a head-final language like English, its first in Italian)
    that is not a spatial word before a preposition ("nel *centro* della tavola" is about the table), else
    a pronoun, else the last content word."""
    idx = element_indices(sent, fe)
    if fe.head is not None:
        h = sent.index_of.get(fe.head)
        if h is not None and h in idx:
            return h
        anomalies["semanticHead outside its element (head re-derived)"] += 1
    else:
        anomalies["element without semanticHead (head derived)"] += 1
    runs: list[list[int]] = []
    for i in idx:
        if sent.is_noun(i):
            if runs and runs[-1][-1] == i - 1:
                runs[-1].append(i)
            else:
                runs.append([i])
    for run in runs:
        head = run[-1] if sent.rules.head_final else run[0]
        if not sent.is_spatial(head) or run is runs[-1]:
            return head
    for i in idx:
        if sent.pos(i) in sent.rules.pronoun_pos or sent.is_pronoun(i):
            return i
    content = [i for i in idx if sent.pos(i) not in sent.rules.determiner | sent.rules.preposition]
    return (content or idx)[-1]


def tage_span(sent: Sentence, fe: FrameElement, head: int, multiword: list[tuple[str, ...]]) -> Span:
    """The tagE argument span: the head with its nominal modifiers inside the element, without article.

    tagE drops articles but keeps other determiners: "the mug" -> "mug", but "my phone", "that person",
    "some bread" stay whole (as in the release)."""
    return _noun_phrase(sent, set(element_indices(sent, fe)), head, multiword)


def _noun_phrase(sent: Sentence, idx: set[int], head: int, multiword: list[tuple[str, ...]]) -> Span:
    """`tage_span` within the token indices ``idx`` (an element, or one phrase of it)."""
    if not sent.is_noun(head):
        return Span(start=head, end=head)
    mods = sent.rules.nominal_modifier
    start = end = head
    while start - 1 in idx and sent.pos(start - 1) in mods:
        start -= 1
    if start - 1 in idx and sent.pos(start - 1) in sent.rules.determiner:  # a determiner opens the phrase
        start -= 1
    if not sent.rules.head_final:  # Italian: adjectives follow the noun ("il libro blu")
        while end + 1 in idx and sent.pos(end + 1) in mods:
            end += 1
    # A multi-word name from the semantic map ("camera da letto", "living room") that covers the head and
    # lies inside the element widens the span to the whole name.
    words = [sent.word(i) for i in range(len(sent.tokens))]
    for name in multiword:
        n = len(name)
        for s in range(max(0, head - n + 1), head + 1):
            if tuple(words[s:s + n]) == name and all(i in idx for i in range(s, s + n)):
                start, end = min(start, s), max(end, s + n - 1)
    while start < head and sent.word(start) in sent.rules.articles:
        start += 1
    return Span(start=start, end=end)


def attribute_modifiers(sent: Sentence, span: Span, head: int) -> list[Modifier]:
    """An attribute word inside the argument other than its head ("the *red* cup": isColour)."""
    return [Modifier(span=Span(start=i, end=i), type=sent.rules.attribute_words[sent.word(i)])
            for i in range(span.start, span.end + 1) if i != head and sent.word(i) in sent.rules.attribute_words]


def spatial_modifiers(sent: Sentence, fe: FrameElement, span: Span, head: int) -> tuple[Modifier, ...]:
    """Modifiers, only where clear: a spatial word before the argument inside the element ("the *left* of",
    "in *front* of") when it is in the language's list and a preposition follows it; and an attribute word
    inside the argument other than its head ("the *red* cup": isColour), as the tagE release marks them."""
    out = attribute_modifiers(sent, span, head)
    for i in element_indices(sent, fe):
        if i >= span.start:
            break
        if sent.is_spatial(i):
            out.append(Modifier(span=Span(start=i, end=i), type=sent.rules.spatial_words[sent.word(i)]))
    return tuple(out)


def _phrase_after(sent: Sentence, idx: set[int], p: int) -> list[int]:
    """The tokens after the preposition at ``p`` up to the next preposition or the element's end."""
    out = []
    i = p + 1
    while i in idx and sent.pos(i) not in sent.rules.preposition:
        out.append(i)
        i += 1
    return out


def _phrase_head(sent: Sentence, tokens: list[int]) -> int | None:
    """The head noun of the first noun run among ``tokens`` (its last noun in English), or None."""
    run: list[int] = []
    for i in tokens:
        if sent.is_noun(i):
            run.append(i)
        elif run:
            break
    if not run:
        return None
    return run[-1] if sent.rules.head_final else run[0]


def _conjuncts(sent: Sentence, tokens: list[int]) -> list[list[int]]:
    parts: list[list[int]] = [[]]
    for i in tokens:
        if sent.pos(i) in sent.rules.conjunction:
            parts.append([])
        else:
            parts[-1].append(i)
    return [p for p in parts if p]


def partitive_span(sent: Sentence, fe: FrameElement, span: Span) -> Span:
    """An object's phrase runs on through "of" inside its element: "a bottle *of wine*" (the release never ends
    a Theme just before "of")."""
    idx = set(element_indices(sent, fe))
    end = span.end
    while end + 1 in idx and sent.word(end + 1) in sent.rules.partitive:
        head = _phrase_head(sent, _phrase_after(sent, idx, end + 1))
        if head is None:
            break
        end = head
    return Span(start=span.start, end=end)


def whole_span(sent: Sentence, fe: FrameElement, span: Span) -> Span:
    """The phrase runs on to the end of its element, short of an attribute preposition ("with")."""
    idx = set(element_indices(sent, fe))
    end = span.end
    while end + 1 in idx and sent.word(end + 1) not in sent.rules.attribute_prepositions:
        end += 1
    return Span(start=span.start, end=end)


def nested_arguments(sent: Sentence, fe: FrameElement, arg_type: str, span: Span, head: int,
                     rules: NestedRules, multiword: list[tuple[str, ...]]) -> list[ElementArgument]:
    """The arguments tagE reads inside one element besides its head's (see `NestedRules`): "to the bench *in the
    living room*" adds a coGoal and an Area on "living room"; "the man *with the green scarf*" a Category."""
    if arg_type not in rules.roles:
        return []
    idx = set(element_indices(sent, fe))
    roles = list(rules.roles[arg_type])
    out: list[ElementArgument] = []

    def add(kind: str | None, tokens: list[int]) -> None:
        h = _phrase_head(sent, tokens)
        if kind is None or h is None:
            return
        np = _noun_phrase(sent, set(tokens), h, multiword)
        out.append(ElementArgument(fe, kind, np, h, tuple(attribute_modifiers(sent, np, h))))

    for p in sorted(i for i in idx if i > span.end and sent.pos(i) in sent.rules.preposition):
        tokens = _phrase_after(sent, idx, p)
        h = _phrase_head(sent, tokens)
        if h is None or sent.is_spatial(h):  # "on the *left side* of the sofa" is about the sofa
            continue
        if sent.word(p) in sent.rules.attribute_prepositions:
            for part in _conjuncts(sent, tokens):
                add(rules.attribute, part)
            continue
        add(roles.pop(0) if roles else None, tokens)
        if sent.is_room(h):
            add(rules.room, tokens)
    return out


def fold_relative(sent: Sentence, per_task: list[tuple[Task, list[ElementArgument]]], rules: NestedRules,
                  counts: Counter, clauses: Counter) -> tuple[list[tuple[Task, list[ElementArgument]]], dict[int, int]]:
    """Fold each relative-clause task ("the radio *that is* on the shelf", a Being_located in HuRIC) into the task
    whose argument ends just before the relative pronoun: its Theme (the pronoun) goes, and its Source becomes
    the antecedent's first nested role (a Theme's Source, a Goal's coGoal); its other place arguments (Area,
    Containing_object) keep their type. The release makes 92 of its 95 such clauses no task. A clause without
    such an antecedent stays a task. Returns the tasks and, for every old task index, its new one."""
    folded: dict[int, int] = {}
    for k, (task, args) in enumerate(per_task):
        p = task.span.start - 1
        if task.type not in rules.relative or p < 0 or sent.word(p) not in sent.rules.relative_pronouns:
            continue
        hosts = [(j, a) for j, (_, other) in enumerate(per_task) if j != k and j not in folded
                 for a in other if a.span.end == p - 1 and not sent.is_pronoun(a.head)]
        if not hosts:
            clauses["kept as a task (no antecedent argument)"] += 1
            continue
        j, host = hosts[0]
        roles = rules.roles.get(host.type, ())
        for a in args:
            if a.span.start <= p:  # the pronoun itself ("that" as the clause's Theme)
                continue
            kind = (roles[0] if roles else None) if a.type == "Source" else a.type
            if kind is not None:
                per_task[j][1].append(ElementArgument(a.element, kind, a.span, a.head, a.modifiers))
                counts[kind] += 1
        folded[k] = j
        clauses["folded into their antecedent's task"] += 1
    kept = [k for k in range(len(per_task)) if k not in folded]
    new_index = {k: i for i, k in enumerate(kept)}
    index = {k: new_index.get(k, new_index.get(folded.get(k, -1), -1)) for k in range(len(per_task))}
    return [per_task[k] for k in kept], index

