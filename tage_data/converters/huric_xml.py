"""Reading HuRIC 2.1 ``.hrc`` files safely into plain dataclasses.

The XML goes through defusedxml with DTDs, entity declarations and external references all forbidden:
a HuRIC file never needs them, so any of them means the file is not what it claims to be. Every element's
source line is recorded while parsing so that structural problems (a frame element pointing at a token
that does not exist, say) can be reported at the line that carries them.

Both frameElement shapes of the HuRIC README are read::

    <frameElement type="Theme" semanticHead="3"> <token id="2"/> <token id="3"/> </frameElement>
    <frameElement> <type name="Theme" semanticHead="3"/> <span startId="2" endId="3"/> </frameElement>

and ``semanticHead`` may be absent in either.

A file is read whole, and parsing takes about 50 times its size in memory (a 50 MB file took 85 s and 2.4 GB):
a file past :data:`MAX_HRC_BYTES` is refused before it is read, as a problem of that file.
"""

from __future__ import annotations

import re

from dataclasses import dataclass, field
from pathlib import Path
from xml.etree.ElementTree import Element, ParseError, TreeBuilder

from defusedxml import DTDForbidden, EntitiesForbidden, ExternalReferenceForbidden
from defusedxml.ElementTree import DefusedXMLParser

from ..errors import InputError
from ..input_files import MiB, read_bytes

MAX_HRC_BYTES = 1 * MiB  # HuRIC 2.1's largest file is 9 KB: one command, its tokens, frames and semantic map


@dataclass(frozen=True)
class Token:
    id: int
    surface: str
    lemma: str
    pos: str


@dataclass(frozen=True)
class FrameElement:
    name: str
    token_ids: tuple[int, ...]  # sorted HuRIC token ids (1-based)
    head: int | None  # HuRIC token id of the semantic head, when given
    line: int


@dataclass(frozen=True)
class Frame:
    name: str
    lexical_unit: tuple[int, ...]
    elements: tuple[FrameElement, ...]
    line: int


@dataclass(frozen=True)
class Entity:
    atom: str
    type: str
    attributes: dict[str, list[str]]
    coordinate: dict[str, float] | None


@dataclass(frozen=True)
class HuricExample:
    id: str
    sentence: str
    tokens: tuple[Token, ...]
    frames: tuple[Frame, ...]
    entities: tuple[Entity, ...]
    groundings: tuple[tuple[int, str], ...]  # (HuRIC token id, atom)
    has_dependencies: bool = False
    warnings: list[str] = field(default_factory=list)


_ASCII_WHOLE = re.compile(r"-?[0-9]{1,9}")  # HuRIC's ids are small: 9 digits bound the int


class HuricFileError(InputError):
    """A ``.hrc`` file that cannot be converted (unsafe, malformed XML, or not HuRIC's structure)."""


class _LineRecordingBuilder(TreeBuilder):
    """A tree builder that remembers the line each element starts on (ElementTree keeps none)."""

    def __init__(self) -> None:
        super().__init__()
        self.lines: dict[int, int] = {}
        self.parser: DefusedXMLParser | None = None

    def start(self, tag, attrs):  # noqa: D401 - TreeBuilder protocol
        el = super().start(tag, attrs)
        if self.parser is not None:
            self.lines[id(el)] = self.parser.parser.CurrentLineNumber
        return el


def parse_xml(data: bytes, file: str) -> tuple[Element, dict[int, int]]:
    """The root element and a map ``id(element) -> line``; :class:`HuricFileError` for anything unsafe or broken."""
    builder = _LineRecordingBuilder()
    parser = DefusedXMLParser(target=builder, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    builder.parser = parser
    try:
        parser.feed(data)
        root = parser.close()
    except DTDForbidden:
        raise HuricFileError("refused: the file declares a DTD (<!DOCTYPE ...>), which could define entities "
                             "or pull in external resources", file=file, line=parser.parser.CurrentLineNumber,
                             fix="HuRIC files need no DTD; remove the DOCTYPE declaration") from None
    except EntitiesForbidden as e:
        raise HuricFileError(f"refused: the file declares an XML entity ({e.name!r})", file=file,
                             line=parser.parser.CurrentLineNumber,
                             fix="entity declarations can expand without bound; remove them") from None
    except ExternalReferenceForbidden:
        raise HuricFileError("refused: the file references an external resource", file=file,
                             line=parser.parser.CurrentLineNumber,
                             fix="remove the external reference; a converter never fetches anything") from None
    except (LookupError, UnicodeError, ValueError) as e:  # an unknown, wrong or (UTF-7, UTF-16) multi-byte encoding
        raise HuricFileError(f"cannot decode the file ({e})", file=file, line=1,
                             fix='HuRIC files are UTF-8: <?xml version="1.0" encoding="UTF-8"?>') from None
    except ParseError as e:
        line, col = e.position
        raise HuricFileError(f"invalid or truncated XML ({_expat_message(e)}, column {col + 1})", file=file,
                             line=line, fix="repair the file, or remove it from the folder") from None
    return root, builder.lines


def _expat_message(e: ParseError) -> str:
    return str(e).split(":", 1)[0]


class _Reader:
    """Walks a parsed file, raising :class:`HuricFileError` with the line of the offending element."""

    def __init__(self, root: Element, lines: dict[int, int], file: str):
        self.root, self.lines, self.file = root, lines, file

    def line(self, el: Element | None) -> int | None:
        return self.lines.get(id(el)) if el is not None else None

    def fail(self, message: str, el: Element | None, fix: str | None = None):
        raise HuricFileError(message, file=self.file, line=self.line(el), fix=fix)

    def int_attr(self, el: Element, name: str, *, required: bool = True) -> int | None:
        value = el.get(name)
        if value is None or value.strip() == "":
            if required:
                self.fail(f"<{el.tag}> has no {name!r} attribute", el)
            return None
        if not _ASCII_WHOLE.fullmatch(value.strip()):  # int() would also take '٣' or '３'
            self.fail(f"<{el.tag}> attribute {name}={value!r} is not a whole number in ASCII digits", el)
        return int(value)

    def read(self) -> HuricExample:
        root = self.root
        if root.tag != "huricExample":
            self.fail(f"root element is <{root.tag}>, not <huricExample>", root, fix="is this a HuRIC .hrc file?")
        commands = root.findall("commands/command")
        if not commands:
            self.fail("no <commands><command> element", root)
        command = commands[0]
        warnings = []
        if len(commands) > 1:
            warnings.append(f"{len(commands)} commands in one file: only the first is converted")
        sentence_el = command.find("sentence")
        sentence = (sentence_el.text or "").strip() if sentence_el is not None else ""
        tokens = self._tokens(command)
        known = {t.id for t in tokens}
        frames = tuple(self._frame(f, known) for f in command.findall("semantics/frames/frame"))
        entities = tuple(self._entity(e) for e in root.findall("semanticMap/entities/entity"))
        groundings = []
        for g in root.findall("lexicalGroundings/lexicalGrounding"):
            tid = self.int_attr(g, "tokenId")
            if tid not in known:
                self.fail(f"lexicalGrounding points at token {tid}, which does not exist", g)
            groundings.append((tid, g.get("atom") or ""))
        deps = command.find("dependencies")
        return HuricExample(id=root.get("id") or Path(self.file).stem, sentence=sentence, tokens=tokens,
                            frames=frames, entities=entities, groundings=tuple(groundings),
                            has_dependencies=deps is not None and len(deps) > 0, warnings=warnings)

    def _tokens(self, command: Element) -> tuple[Token, ...]:
        tokens_el = command.find("tokens")
        if tokens_el is None or not len(tokens_el):
            self.fail("the command has no <tokens>", command)
        out: dict[int, Token] = {}
        for t in tokens_el.findall("token"):
            tid = self.int_attr(t, "id")
            if tid in out:
                self.fail(f"token id {tid} appears twice", t)
            surface = t.get("surface")
            if surface is None or not surface.strip():
                self.fail(f"token {tid} has no surface form", t)
            out[tid] = Token(tid, surface, t.get("lemma") or surface, t.get("pos") or "")
        return tuple(out[k] for k in sorted(out))

    def _ids(self, el: Element, known: set[int]) -> tuple[int, ...]:
        ids = []
        for t in el.findall("token"):
            tid = self.int_attr(t, "id")
            if tid not in known:
                self.fail(f"<{el.tag}> refers to token {tid}, which does not exist", t)
            ids.append(tid)
        return tuple(sorted(set(ids)))

    def _frame(self, f: Element, known: set[int]) -> Frame:
        name = f.get("name")
        if not name:
            self.fail("<frame> has no name", f)
        lu = f.find("lexicalUnit")
        lexical_unit = self._ids(lu, known) if lu is not None else ()
        if not lexical_unit:
            self.fail(f"frame {name} has no lexical unit tokens", f)
        elements = tuple(self._element(fe, known, name) for fe in f.findall("frameElements/frameElement"))
        return Frame(name, lexical_unit, elements, self.line(f) or 0)

    def _element(self, fe: Element, known: set[int], frame: str) -> FrameElement:
        type_el = fe.find("type")
        if type_el is not None:  # shape 2: <type name semanticHead/> + <span startId endId/>
            name = type_el.get("name")
            head = self.int_attr(type_el, "semanticHead", required=False)
            span = fe.find("span")
            if span is None:
                self.fail(f"frame element {name} of {frame} has a <type> but no <span>", fe)
            start, end = self.int_attr(span, "startId"), self.int_attr(span, "endId")
            if end < start:
                self.fail(f"frame element {name} of {frame}: span endId {end} is before startId {start}", span)
            ids = tuple(range(start, end + 1))
            missing = [i for i in ids if i not in known]
            if missing:
                self.fail(f"frame element {name} of {frame}: span {start}-{end} covers tokens that do not exist", span)
        else:  # shape 1: type/semanticHead attributes and a list of <token id>
            name = fe.get("type")
            head = self.int_attr(fe, "semanticHead", required=False)
            ids = self._ids(fe, known)
        if not name:
            self.fail(f"a frame element of {frame} has no type", fe)
        if not ids:
            self.fail(f"frame element {name} of {frame} covers no tokens", fe)
        # A semanticHead outside the element (or naming no token) occurs in the real data; the converter
        # treats it as missing and counts it, rather than refusing an otherwise good file.
        return FrameElement(name, ids, head, self.line(fe) or 0)

    def _entity(self, e: Element) -> Entity:
        attributes = {a.get("name") or "": [(v.text or "").strip() for v in a.findall("value")]
                      for a in e.findall("attributes/attribute")}
        coord = e.find("coordinate")
        coordinate = None
        if coord is not None:
            try:
                coordinate = {k: float(v) for k, v in coord.attrib.items()}
            except ValueError:
                self.fail(f"entity {e.get('atom')!r}: a coordinate is not a number", coord)
        return Entity(e.get("atom") or "", e.get("type") or "", attributes, coordinate)


def read_hrc(path: Path, display: str | None = None) -> HuricExample:
    """Read one ``.hrc`` file. ``display`` is the name used in error messages (default: the path)."""
    name = display or str(path)
    try:
        data = read_bytes(path, "HuRIC file", max_bytes=MAX_HRC_BYTES)
    except InputError as e:
        raise HuricFileError(e.message, file=name, fix=e.fix) from None
    root, lines = parse_xml(data, name)
    return _Reader(root, lines, name).read()
