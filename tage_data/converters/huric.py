"""HuRIC 2.1 -> tagE.

Each ``.hrc`` file holds one command. Its frames become tagE tasks and its frame elements arguments,
through the mapping in ``schemas/mappings/huric.json`` (data, not code). Arguments are either HuRIC's whole
constituents (``spans="huric"``) or trimmed to the tagE convention (``spans="tage"``): the noun phrase
around the semantic head without determiner, with a spatial word such as "left" in "to the left of the tv"
kept as a modifier. The semantic map and the gold lexical groundings give a grounding layer, with the
entity types mapped onto a detector vocabulary by a mapping file, or kept as their own vocabulary.

The HuRIC side of every instruction (file, example id, subset, language, the original frames with 0-based
token indices, the semantic map and the groundings) is kept in ``provenance.extra``: a downstream grounder
needs the map, and an auditor the original annotation.

A file that is unsafe or broken is reported by name and line; the rest of the corpus still converts.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..grounding import tags_from_chunks
from ..inventory import DEFAULT_VOCABULARY
from ..model import Argument, GroundingLayer, Instruction, Provenance, Span, Status, Task
from .base import Converter, CorpusInfo, import_corpus
from .huric_mapping import HuricMapping, TypeMap, load_mapping, load_type_map
from .huric_readme import ConvertedCounts, ReadmeComparison, compare_with_readme, read_readme_tables
from .huric_spans import (ElementArgument, Sentence, element_indices, find_head, fold_relative, nested_arguments,
                          partitive_span, spatial_modifiers, tage_span, whole_span)
from .huric_xml import HuricExample, HuricFileError, read_hrc

CORPUS = "huric"  # the name of its recipe in corpora/recipes, so `tage stats` finds the reference
REPORT = "huric-report.json"
VERSION = "2.1"
SPAN_MODES = ("tage", "huric")
DEFAULT_LANGUAGE = "en"


# ----------------------------------------------------------------------------------------------- options & report

@dataclass(frozen=True)
class HuricOptions:
    spans: str = "tage"  # "tage" or "huric"
    keep_unmapped: bool = False
    resolve_pronouns: bool = False
    vocabulary: str | None = DEFAULT_VOCABULARY  # None: no grounding layer; "huric-types": the map's own types
    type_map: Path | None = None
    mapping: Path | None = None
    languages: tuple[str, ...] = ()  # empty: every language found


@dataclass
class FileProblem:
    file: str
    line: int | None
    message: str
    fix: str | None = None

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line else self.file
        return f"{where}: {self.message}" + (f" (fix: {self.fix})" if self.fix else "")


@dataclass
class HuricReport:
    files: int = 0
    converted: int = 0
    problems: list[FileProblem] = field(default_factory=list)
    examples: Counter = field(default_factory=Counter)  # language -> examples converted
    frames_mapped: Counter = field(default_factory=Counter)  # (huric frame, task type) -> n
    frames_unmapped: Counter = field(default_factory=Counter)  # huric frame -> n (dropped or kept)
    elements_mapped: Counter = field(default_factory=Counter)  # (huric element, argument type) -> n
    elements_unmapped: Counter = field(default_factory=Counter)  # huric element -> n (dropped or kept)
    anomalies: Counter = field(default_factory=Counter)  # what -> n
    pronouns: Counter = field(default_factory=Counter)  # resolved by grounding / by position / unresolved
    grounding: Counter = field(default_factory=Counter)  # tagged, and why not
    unmapped_types: Counter = field(default_factory=Counter)  # entity type -> n (grounded token, no class)
    nested: Counter = field(default_factory=Counter)  # argument type -> n read inside another's element
    relative: Counter = field(default_factory=Counter)  # relative-clause tasks folded / kept
    status: Counter = field(default_factory=Counter)
    comparison: "ReadmeComparison | None" = None

    def as_dict(self) -> dict:
        def keyed(c: Counter) -> dict:
            return {" -> ".join(k) if isinstance(k, tuple) else k: v for k, v in sorted(c.items())}
        return {
            "files": self.files, "converted": self.converted,
            "problems": [p.__dict__ for p in self.problems],
            "examples": dict(self.examples), "status": dict(self.status),
            "frames_mapped": keyed(self.frames_mapped), "frames_unmapped": keyed(self.frames_unmapped),
            "elements_mapped": keyed(self.elements_mapped), "elements_unmapped": keyed(self.elements_unmapped),
            "anomalies": keyed(self.anomalies), "pronouns": keyed(self.pronouns),
            "grounding": keyed(self.grounding), "unmapped_entity_types": keyed(self.unmapped_types),
            "nested_arguments": keyed(self.nested), "relative_clauses": keyed(self.relative),
            "readme_comparison": self.comparison.as_dict() if self.comparison else None,
        }


# ----------------------------------------------------------------------------------------------- conversion

def language_and_subset(path: Path, languages: Iterable[str]) -> tuple[str | None, str | None]:
    """HuRIC's layout says the language and subset: ``.../en/<subset>/x.hrc``, ``.../it/x.hrc``. The last
    folder named like a known language wins, so DIR may be the corpus, a language or a subset folder."""
    folders = Path(path).resolve().parts[:-1]
    known = set(languages)
    for i in range(len(folders) - 1, -1, -1):
        if folders[i] in known:
            return folders[i], folders[i + 1] if i + 1 < len(folders) else None
    return None, None


def _entity_dict(e) -> dict:
    d: dict[str, Any] = {"atom": e.atom, "type": e.type}
    refs = e.attributes.get("lexical_references")
    if refs:
        d["lexical_references"] = refs
    other = {k: (v[0] if len(v) == 1 else v) for k, v in e.attributes.items() if k != "lexical_references"}
    if other:
        d["attributes"] = other
    if e.coordinate:
        d["coordinate"] = e.coordinate
    return d


def _resolve_pronoun(sent: Sentence, i: int, role: str, args: list[ElementArgument], atom_of: dict[int, str],
                     counts: Counter) -> ElementArgument | None:
    """The antecedent of the pronoun at ``i`` (an argument of type ``role``): a non-pronoun argument grounded
    to the same entity; else the nearest preceding noun argument of the same family (an object for an
    object, a place for a place: "take the box and inspect *it*", "look at the table and leave the box on
    *it*"); else the nearest preceding noun argument that is not the agent or recipient."""
    atom = atom_of.get(i)
    if atom:
        for a in args:
            if a.span.start < i and not sent.is_pronoun(a.head) and atom_of.get(a.head) == atom:
                counts["resolved through the lexical groundings"] += 1
                return a
    before = [a for a in args if a.span.end < i and sent.is_noun(a.head) and a.type not in _NOT_ANTECEDENTS]
    family = next((f for f in _FAMILIES if role in f), None)
    same = [a for a in before if family and a.type in family]
    if same:
        counts["resolved to the nearest preceding argument of the same kind"] += 1
        return max(same, key=lambda a: (a.span.end, -len(a.span)))
    if before:
        counts["resolved to the nearest preceding noun argument"] += 1
        return max(before, key=lambda a: (a.span.end, -len(a.span)))
    counts["left unresolved (no antecedent found)"] += 1
    return None


_NOT_ANTECEDENTS = frozenset({"Agent", "Recipient"})
_FAMILIES = (frozenset({"Theme", "Device", "Container_portal", "Containing_object", "Cotheme", "Category"}),
             frozenset({"Goal", "Source", "Area", "coGoal", "coSource"}))


def convert_example(ex: HuricExample, rel: Path, options: HuricOptions, mapping: HuricMapping,
                    type_map: TypeMap | None, report: HuricReport, lang: str = "en",
                    subset: str | None = None) -> Instruction:
    rules = mapping.language(lang)
    index_of = {t.id: i for i, t in enumerate(ex.tokens)}
    sent = Sentence(ex.tokens, rules, index_of)
    tokens = tuple("_".join(t.surface.split()) for t in ex.tokens)
    notes: list[str] = list(ex.warnings)
    if ex.sentence and ex.sentence.split() != list(tokens):
        notes.append("the <sentence> differs from the joined tokens; the tokens are used")
        report.anomalies["sentence differs from its tokens"] += 1

    atoms = {e.atom: e for e in ex.entities}
    atom_of = {index_of[tid]: atom for tid, atom in ex.groundings}
    multiword = sorted({tuple(ref.lower().split()) for e in ex.entities
                        for ref in e.attributes.get("lexical_references", ()) if len(ref.split()) > 1},
                       key=len, reverse=True)

    tasks: list[Task] = []
    frames_out: list[dict] = []
    unmapped = False  # a frame or element without a tagE counterpart (dropped, or kept under its HuRIC name)
    all_args: list[ElementArgument] = []
    per_task: list[tuple[Task, list[ElementArgument]]] = []
    for frame in ex.frames:
        lu = sorted(index_of[t] for t in frame.lexical_unit)
        frame_rule, task_type = mapping.rule_for(frame, frozenset(sent.lemma(i) for i in lu))
        frame_record = {"frame": frame.name, "lexical_unit": [lu[0], lu[-1]], "elements": []}
        while len(lu) > 1 and sent.pos(lu[0]) in rules.expletive:  # "there is": tagE's task phrase is "is"
            lu = lu[1:]
        frames_out.append(frame_record)
        keep = task_type is not None or options.keep_unmapped
        if task_type is None:
            report.frames_unmapped[frame.name] += 1
            unmapped = True
            task_type = frame.name
        else:
            report.frames_mapped[(frame.name, task_type)] += 1
        names = {e.name for e in frame.elements}
        args: list[ElementArgument] = []
        for fe in frame.elements:
            idx = element_indices(sent, fe)
            if idx != list(range(idx[0], idx[-1] + 1)):
                report.anomalies["element with non-contiguous tokens (gaps filled)"] += 1
            head = find_head(sent, fe, report.anomalies)
            frame_record["elements"].append({"element": fe.name, "start": idx[0], "end": idx[-1], "head": head})
            if not keep:
                continue
            # "in the bin" is a container, "in front of the door" is not
            inside = sent.word(idx[0]) in rules.containment and not any(sent.is_spatial(i) for i in idx if i < head)
            arg_type = mapping.element_type(frame_rule, fe.name, names, sent.is_room(head), inside)
            if arg_type is None:
                report.elements_unmapped[fe.name] += 1
                unmapped = True
                if not options.keep_unmapped:
                    continue
                arg_type = fe.name
            else:
                report.elements_mapped[(fe.name, arg_type)] += 1
            if options.spans == "tage":
                span = tage_span(sent, fe, head, multiword)
                if arg_type in mapping.nested.partitive:
                    span = partitive_span(sent, fe, span)
                if arg_type in mapping.nested.whole:
                    span = whole_span(sent, fe, span)
                mods = spatial_modifiers(sent, fe, span, head)
            else:
                span, mods = Span(start=idx[0], end=idx[-1]), ()
            args.append(ElementArgument(fe, arg_type, span, head, mods))
            for extra_type in mapping.also_types(frame_rule, fe.name, sent.is_room(head), inside):
                if extra_type != arg_type:
                    args.append(ElementArgument(fe, extra_type, span, head, mods))
                    report.elements_mapped[(fe.name, extra_type)] += 1
            if options.spans == "tage":
                for extra in nested_arguments(sent, fe, arg_type, span, head, mapping.nested, multiword):
                    args.append(extra)
                    report.nested[extra.type] += 1
        if keep:
            frame_record["task"] = len(per_task)
            per_task.append((Task(span=Span(start=lu[0], end=lu[-1]), type=task_type), args))
            all_args.extend(args)

    if options.spans == "tage" and mapping.nested.relative:
        per_task, index = fold_relative(sent, per_task, mapping.nested, report.nested, report.relative)
        for record in frames_out:
            if "task" in record:
                record["task"] = index[record["task"]]
        all_args = [a for _, args in per_task for a in args]

    if options.resolve_pronouns:
        for _, args in per_task:
            for a in args:
                if len(a.span) == 1 and sent.is_pronoun(a.span.start):
                    target = _resolve_pronoun(sent, a.span.start, a.type, all_args, atom_of, report.pronouns)
                    if target is not None:  # the antecedent's span, without its spatial modifiers
                        a.span, a.head, a.modifiers = target.span, target.head, ()

    for task, args in per_task:
        arguments = tuple(dict.fromkeys(Argument(span=a.span, type=a.type, modifiers=a.modifiers) for a in args))
        tasks.append(task.model_copy(update={"arguments": arguments}))

    grounding: tuple[GroundingLayer, ...] = ()
    if type_map is not None:
        if ex.groundings:
            grounding = (_grounding_layer(len(tokens), all_args, atom_of, atoms, type_map, report),)
        else:
            report.grounding["instructions without lexicalGroundings (no layer)"] += 1

    if not tasks:
        status = Status.todo
        notes.append("no frame has a tagE counterpart: the task layer is empty")
    elif unmapped:
        status = Status.needs_review
        notes.append("frames or frame elements without a tagE counterpart were "
                     + ("kept under their HuRIC names" if options.keep_unmapped else "dropped"))
    else:
        status = Status.done
    report.status[status.value] += 1

    # Everything the file said that the task layer does not: a downstream grounder needs the map, an
    # auditor the original frames (0-based token indices), and both the file, subset and language.
    extra: dict[str, Any] = {
        "version": VERSION, "language": lang, "subset": subset, "sentence": ex.sentence, "spans": options.spans,
        "frames": frames_out, "semantic_map": [_entity_dict(e) for e in ex.entities],
        "lexical_groundings": [{"token": index_of[t], "atom": a} for t, a in ex.groundings]}
    parts = ["huric", lang] + ([subset] if subset else []) + [ex.id]
    return Instruction(
        id="/".join(parts), text=" ".join(tokens), tokens=tokens, tasks=tuple(tasks), grounding=grounding,
        split=lang, status=status, annotator="huric",
        provenance=Provenance(corpus=CORPUS, original_id=ex.id, file=rel.as_posix(), extra=extra),
        notes=tuple(notes))


def _grounding_layer(n: int, args: list[ElementArgument], atom_of: dict[int, str], atoms: dict, type_map: TypeMap,
                     report: HuricReport) -> GroundingLayer:
    """Chunks over each argument's grounded head: the run of tokens grounded to the head's entity."""
    items: list[tuple[Span, str]] = []
    for a in args:
        atom = atom_of.get(a.head)
        if atom is None:
            inside = {atom_of[i] for i in range(a.span.start, a.span.end + 1) if i in atom_of}
            atom = inside.pop() if len(inside) == 1 else None
            if atom is None:
                report.grounding["arguments with no grounded token"] += 1
                continue
        entity = atoms.get(atom)
        if entity is None:
            report.grounding["groundings to an atom missing from the semantic map"] += 1
            continue
        label, why = type_map.label(entity.type)
        if label is None:
            report.grounding[f"arguments whose entity {why}"] += 1
            report.unmapped_types[entity.type or "(empty)"] += 1
            continue
        ids = [i for i in range(a.span.start, a.span.end + 1) if atom_of.get(i) == atom]
        start = end = ids[0] if a.head not in ids else a.head
        while start - 1 in ids:
            start -= 1
        while end + 1 in ids:
            end += 1
        items.append((Span(start=start, end=end), label))
        report.grounding["arguments grounded"] += 1
    tags, conflicts = tags_from_chunks(n, items)
    report.grounding["grounding conflicts (overlapping chunks of different classes)"] += len(conflicts)
    return GroundingLayer(vocabulary=type_map.vocabulary, tags=tags)


# ----------------------------------------------------------------------------------------------- corpus

def hrc_files(folder: Path) -> list[Path]:
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("not a folder", file=str(folder), fix="pass the HuRIC folder holding en/ and it/")
    files = sorted(folder.rglob("*.hrc"))
    if not files:
        raise InputError("no .hrc files under this folder", file=str(folder),
                         fix="pass the HuRIC 2.1 folder (holding en/<subset>/*.hrc and it/*.hrc)")
    return files


def iter_huric(folder: Path, options: HuricOptions, report: HuricReport) -> Iterator[Instruction]:
    """Convert every readable file; a broken one is recorded in ``report.problems`` and skipped."""
    folder = Path(folder)
    mapping = load_mapping(options.mapping)
    type_map = load_type_map(options.vocabulary, options.type_map) if options.vocabulary else None
    seen: set[str] = set()
    for path in hrc_files(folder):
        rel = path.relative_to(folder)
        lang, subset = language_and_subset(path, mapping.languages)
        if lang is None:
            lang = DEFAULT_LANGUAGE
            report.anomalies[f"file outside a language folder ({DEFAULT_LANGUAGE} assumed)"] += 1
        if options.languages and lang not in options.languages:
            continue
        report.files += 1
        try:
            ex = read_hrc(path, display=rel.as_posix())
            ins = convert_example(ex, rel, options, mapping, type_map, report, lang, subset)
        except HuricFileError as e:
            report.problems.append(FileProblem(e.file or rel.as_posix(), e.line, e.message, e.fix))
            continue
        if ins.id in seen:  # two files with one example id: keep both, told apart by file name
            ins = ins.model_copy(update={"id": f"{ins.id}~{path.stem}"})
            report.anomalies["duplicate example id (file name appended)"] += 1
        seen.add(ins.id)
        report.converted += 1
        report.examples[lang] += 1
        yield ins
    if report.converted == 0:  # raised inside the corpus writer, so nothing replaces the output folder
        if report.files == 0:
            raise InputError(f"no .hrc file in the languages asked for ({', '.join(options.languages)})",
                             file=str(folder), fix=f"languages here: {', '.join(sorted(mapping.languages))}")
        raise InputError("no file could be converted", file=str(folder),
                         fix="; ".join(str(p) for p in report.problems[:3]) or None)


class HuricConverter(Converter[HuricReport]):
    """A HuRIC 2.1 folder; ``huric-report.json`` beside the instruction files holds the report, with the
    counts compared against HuRIC's README (``readme``, default ``FOLDER/README.md``) where there is one."""

    def __init__(self, folder: Path | str, options: HuricOptions = HuricOptions(), readme: Path | None = None):
        if options.spans not in SPAN_MODES:
            raise InputError(f"unknown span convention {options.spans!r}", fix="use 'tage' or 'huric'")
        self.folder, self.options = Path(folder), options
        self.readme = Path(readme) if readme else self.folder / "README.md"
        self.info = CorpusInfo.from_recipe(CORPUS, version=VERSION)
        self.report = HuricReport()

    def inputs(self) -> tuple[Path, ...]:
        return (self.folder, self.readme)

    def instructions(self) -> Iterator[Instruction]:
        tables = read_readme_tables(self.readme) if self.readme.exists() else None
        counts = ConvertedCounts()
        for ins in iter_huric(self.folder, self.options, self.report):
            counts.add(ins)
            yield ins
        self.report.comparison = compare_with_readme(counts, tables, self.options.languages)

    def report_files(self) -> dict[str, str]:
        return {REPORT: json.dumps(self.report.as_dict(), indent=2, ensure_ascii=False) + "\n"}


def import_huric(folder: Path, out: Path, options: HuricOptions = HuricOptions(),
                 readme: Path | None = None, *, allow_empty: bool = False) -> HuricReport:
    """Convert a HuRIC folder into a tagE corpus at ``out`` and compare the result with HuRIC's README."""
    return import_corpus(HuricConverter(folder, options, readme), out, allow_empty=allow_empty)
