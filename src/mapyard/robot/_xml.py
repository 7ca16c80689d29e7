"""Hostile-input-safe XML parsing shared by the URDF, xacro, Collada and SRDL readers.

Robot descriptions come from outside (uploads, other people's repositories), so every XML document
is parsed with :mod:`defusedxml` and screened before anything else looks at it:

- the input is at most ``max_bytes`` long (32 MiB by default);
- external entities, external DTD subsets, parameter entities and unparsed (``NDATA``) entities are
  refused, so nothing is ever read from disk or the network;
- internal general entities (``<!ENTITY knowrob "http://knowrob.org/kb/knowrob.owl#">``, used by
  every KnowRob OWL file) are allowed, but only flat ones (no entity references inside an entity
  value), and only when the expanded document stays within ``max_bytes``: the bound
  ``sum(count(&name;) * len(value))`` is computed from the raw text when the DTD ends, before expat
  expands anything. This refuses billion-laughs and quadratic-blowup documents no matter which expat
  version Python was built with.

pyoxigraph (checked with 0.5) expands nested entities itself without a limit: a 1 KiB billion-laughs
file becomes a 3 GB literal after 15 s. It refuses external entities (with a confusing "should be
enclosed in double quotes" message) and also single-quoted internal entity values. So SRDL text
never reaches pyoxigraph directly: :func:`to_plain_xml` re-serialises the screened, entity-expanded
tree without any DTD.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

from defusedxml import DefusedXmlException
from defusedxml.ElementTree import DefusedXMLParser

from mapyard.errors import RobotModelError

DEFAULT_MAX_BYTES = 32 * 1024 * 1024
"""Default input size limit in bytes for robot descriptions and mesh files."""

_ENTITY_REF = re.compile(r"&([A-Za-z_:][-A-Za-z0-9._:]*);")


class _ScreeningParser(DefusedXMLParser):
    """defusedxml's ElementTree parser admitting flat internal entities within a size budget."""

    def __init__(self, text: str, source: str, max_expanded: int) -> None:
        super().__init__(forbid_dtd=False, forbid_entities=True, forbid_external=True)
        self._text = text
        self._source = source
        self._max_expanded = max_expanded
        self._entity_sizes: dict[str, int] = {}
        self.parser.StartDoctypeDeclHandler = self._start_doctype
        self.parser.EndDoctypeDeclHandler = self._end_doctype

    def _fail(self, message: str) -> None:
        line = self.parser.CurrentLineNumber
        raise RobotModelError(f"{self._source}: line {line}: {message}")

    def _start_doctype(
        self, name: str, sysid: str | None, pubid: str | None, has_internal_subset: int
    ) -> None:
        if sysid or pubid:
            self._fail(f"external DTD {sysid or pubid!r} of <!DOCTYPE {name}> refused")

    def defused_entity_decl(
        self,
        name: str,
        is_parameter_entity: int,
        value: str | None,
        base: str | None,
        sysid: str | None,
        pubid: str | None,
        notation_name: str | None,
    ) -> None:
        if is_parameter_entity:
            self._fail(f"parameter entity <!ENTITY % {name}> refused")
        if value is None:
            self._fail(f"external entity <!ENTITY {name} SYSTEM {sysid!r}> refused")
            return
        if "&" in value:
            self._fail(f"entity {name!r} refers to other entities (nested entities are refused)")
        self._entity_sizes[name] = len(value)

    def defused_unparsed_entity_decl(
        self, name: str, base: str | None, sysid: str | None, pubid: str | None, notation: str
    ) -> None:
        self._fail(f"unparsed entity <!ENTITY {name} ... NDATA {notation}> refused")

    def defused_external_entity_ref_handler(
        self, context: str, base: str | None, sysid: str | None, pubid: str | None
    ) -> None:
        self._fail(f"external entity reference {sysid!r} refused")

    def _end_doctype(self) -> None:
        if not self._entity_sizes:
            return
        counts = Counter(m.group(1) for m in _ENTITY_REF.finditer(self._text))
        expanded = sum(size * counts[name] for name, size in self._entity_sizes.items())
        if len(self._text) + expanded > self._max_expanded:
            self._fail(
                f"entity expansion would grow the document to about {len(self._text) + expanded} "
                f"characters, more than the limit of {self._max_expanded}"
            )


def check_size(size: int, max_bytes: int, source: str) -> None:
    """Raise :class:`RobotModelError` when an input of ``size`` bytes exceeds ``max_bytes``."""
    if max_bytes <= 0:
        raise RobotModelError(f"max_bytes must be positive, got {max_bytes}")
    if size > max_bytes:
        raise RobotModelError(
            f"{source}: input is {size} bytes, more than the limit of {max_bytes} bytes "
            "(pass a larger max_bytes if the file is genuine)"
        )


def read_limited(path: Path, max_bytes: int) -> bytes:
    """Read at most ``max_bytes`` from ``path``; larger files raise :class:`RobotModelError`."""
    try:
        with path.open("rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise RobotModelError(f"{path}: cannot read: {exc.strerror or exc}") from None
    check_size(len(data), max_bytes, str(path))
    return data


def decode_text(data: str | bytes, source: str) -> str:
    """Decode XML bytes to text (UTF-8, or UTF-16 with a byte order mark)."""
    if isinstance(data, str):
        return data
    try:
        if data.startswith((b"\xff\xfe", b"\xfe\xff")):
            return data.decode("utf-16")
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise RobotModelError(
            f"{source}: not UTF-8 text: {exc.reason} at byte {exc.start}"
        ) from None


def parse_xml(data: str | bytes, source: str, *, max_bytes: int = DEFAULT_MAX_BYTES) -> ET.Element:
    """Parse an XML document safely (see the module docstring for what is refused).

    Args:
        data: the document, as text or UTF-8/UTF-16 bytes.
        source: name of the document for error messages (a file path or ``"<string>"``).
        max_bytes: size limit of the input and of the entity-expanded document.

    Returns:
        The root element, with internal entities expanded.

    Raises:
        RobotModelError: malformed, oversized or hostile XML; the message names ``source``.
    """
    check_size(
        len(data) if isinstance(data, bytes) else len(data.encode("utf-8")), max_bytes, source
    )
    text = decode_text(data, source)
    if text.startswith("<?xml"):
        # The text is already decoded; an encoding="..." declaration would only mislead expat.
        text = re.sub(r"^<\?xml[^>]*\?>", "", text, count=1)
    parser = _ScreeningParser(text, source, max_bytes)
    try:
        parser.feed(text)
        root: ET.Element = parser.close()
    except ET.ParseError as exc:
        raise RobotModelError(f"{source}: malformed XML: {exc}") from None
    except DefusedXmlException as exc:
        raise RobotModelError(f"{source}: refused XML construct: {exc}") from None
    return root


def to_plain_xml(root: ET.Element, source: str) -> str:
    """Serialise a screened tree as XML without DTD or entities (for parsers that expand them)."""
    try:
        return ET.tostring(root, encoding="unicode")
    except RecursionError:
        raise RobotModelError(f"{source}: XML elements are nested too deeply") from None


def local_name(tag: str) -> str:
    """``"{ns}name"`` -> ``"name"``."""
    return tag.rsplit("}", 1)[-1]


def namespace(tag: str) -> str:
    """``"{ns}name"`` -> ``"ns"`` (empty string when there is none)."""
    return tag[1:].split("}", 1)[0] if tag.startswith("{") else ""
