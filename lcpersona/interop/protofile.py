"""A reader for the proto2 subset lcpersona's ``.proto`` files use, into real protobuf classes.

There is no ``protoc`` among lcpersona's dependencies, so the project's ``.proto`` files (Apollo's
message definitions, written for lcpersona) are read here into ``FileDescriptorProto`` objects and
built by protobuf's own descriptor pool and message factory. The messages are then ordinary
protobuf messages: :mod:`google.protobuf.text_format` parses and prints them.

Supported: ``syntax = "proto2";``, ``package``, ``import``, comments (``//`` and ``/* */``),
top-level ``message`` blocks with ``optional`` / ``required`` / ``repeated`` fields of the scalar
types or of other messages, and ``[default = ...]``. Anything else is refused with the line.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from lcpersona.errors import InteropError

__all__ = ["ProtoLibrary"]

_SCALARS = {
    "double": 1, "float": 2, "int64": 3, "uint64": 4, "int32": 5, "bool": 8, "string": 9,
    "bytes": 12, "uint32": 13, "sint32": 17, "sint64": 18,
}  # fmt: skip
_LABELS = {"optional": 1, "required": 2, "repeated": 3}
_TOKEN = re.compile(r'"[^"]*"|[A-Za-z_][\w.]*|-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?|[{}\[\]=;]')
_FIELD = re.compile(
    r"^(optional|required|repeated)\s+([\w.]+)\s+(\w+)\s*=\s*(\d+)\s*(?:\[\s*default\s*=\s*([^\]]+?)\s*\])?\s*;$"
)


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


class ProtoLibrary:
    """The messages of the ``.proto`` files under ``root`` (imports resolve against ``root``)."""

    def __init__(self, root: str | Path) -> None:
        from google.protobuf import descriptor_pool

        self.root = Path(root)
        self._pool = descriptor_pool.DescriptorPool()
        self._loaded: set[str] = set()

    def load(self, relpath: str) -> None:
        """Read ``root/relpath`` (and what it imports) into the pool."""
        if relpath in self._loaded:
            return
        path = self.root / relpath
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise InteropError(f"{path}: cannot read the .proto file ({exc.strerror or exc}).") from None
        fdp, imports = self._parse(_strip_comments(text), relpath)
        for dep in imports:
            self.load(dep)
        self._pool.Add(fdp)
        self._loaded.add(relpath)

    def message_class(self, full_name: str) -> Callable[..., Any]:
        """The Python class of a loaded message, e.g. ``"apollo.planning.LaneChangePathConfig"``."""
        from google.protobuf import message_factory

        try:
            desc = self._pool.FindMessageTypeByName(full_name)
        except KeyError:
            raise InteropError(f"No message {full_name!r} in the loaded .proto files.") from None
        get = getattr(message_factory, "GetMessageClass", None)
        if get is not None:  # protobuf >= 4.22
            return get(desc)  # type: ignore[no-any-return]
        return message_factory.MessageFactory(self._pool).GetPrototype(desc)  # type: ignore[no-any-return]

    # ------------------------------------------------------------------ parsing
    def _parse(self, text: str, relpath: str) -> tuple[Any, list[str]]:
        from google.protobuf import descriptor_pb2

        fdp = descriptor_pb2.FileDescriptorProto(name=relpath, syntax="proto2")
        imports: list[str] = []
        statements = self._statements(text, relpath)
        package = ""
        i = 0
        while i < len(statements):
            stmt = statements[i]
            if stmt.startswith("syntax"):
                if '"proto2"' not in stmt:
                    raise InteropError(f"{relpath}: only proto2 files are supported ({stmt!r}).")
            elif stmt.startswith("package "):
                package = stmt.split()[1].rstrip(";")
                fdp.package = package
            elif stmt.startswith("import "):
                dep = stmt.split('"')[1]
                imports.append(dep)
                fdp.dependency.append(dep)
            elif stmt.startswith("message "):
                name = stmt.split()[1]
                msg = fdp.message_type.add(name=name)
                i += 1
                while statements[i] != "}":
                    self._field(msg, statements[i], package, relpath)
                    i += 1
            else:
                raise InteropError(f"{relpath}: unsupported statement {stmt!r}.")
            i += 1
        return fdp, imports

    @staticmethod
    def _statements(text: str, relpath: str) -> list[str]:
        """Split into ``...;`` statements, ``message X {`` openers and ``}`` closers."""
        out: list[str] = []
        buf: list[str] = []
        depth = 0
        for tok in _TOKEN.findall(text):
            if tok == "{":
                out.append(" ".join(buf) + " {")
                buf = []
                depth += 1
                if depth > 1:
                    raise InteropError(f"{relpath}: nested blocks are not supported.")
            elif tok == "}":
                if buf or depth == 0:
                    raise InteropError(f"{relpath}: unbalanced braces or a statement without ';'.")
                out.append("}")
                depth -= 1
            elif tok == ";":
                out.append(" ".join(buf) + ";")
                buf = []
            else:
                buf.append(tok)
        if buf or depth:
            raise InteropError(f"{relpath}: the file ends inside a statement or block.")
        # re-join the tokens of a field so the field pattern sees "name = 1 [ default = 2 ]"
        return [re.sub(r"\s*([\[\]=])\s*", r" \1 ", s).replace(" ;", ";").strip() for s in out]

    @staticmethod
    def _field(msg: Any, stmt: str, package: str, relpath: str) -> None:
        m = _FIELD.match(re.sub(r"\s+", " ", stmt).replace("[ ", "[").replace(" ]", "]"))
        if not m:
            raise InteropError(f"{relpath}: unsupported field {stmt!r} in message {msg.name}.")
        label, ftype, name, number, default = m.groups()
        field = msg.field.add(name=name, number=int(number), label=_LABELS[label])
        if ftype in _SCALARS:
            field.type = _SCALARS[ftype]
        else:
            field.type = 11  # TYPE_MESSAGE
            field.type_name = ftype if ftype.startswith(".") else f".{package}.{ftype}" if package else f".{ftype}"
        if default is not None:
            field.default_value = default.strip().strip('"')


def load_messages(root: str | Path, files: Iterable[str]) -> ProtoLibrary:
    """A :class:`ProtoLibrary` with ``files`` loaded."""
    lib = ProtoLibrary(root)
    for f in files:
        lib.load(f)
    return lib
