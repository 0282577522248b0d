"""ROS 2 message types by name: normalisation, Python classes, MCAP schema text and type hashes."""

from __future__ import annotations

import functools
import importlib
import json
import re
import sys
from pathlib import Path

from ..estimator import NS

DEFINITION_SEPARATOR = "=" * 80
_TYPE_NAME = re.compile(r"([A-Za-z]\w*)/(?:(msg|srv|action)/)?([A-Za-z]\w*)")
_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string wstring".split()
)


def normalize_type_name(name: str) -> str:
    """Return "pkg/msg/Type" for "pkg/Type" or "pkg/msg/Type"; srv and action types keep theirs."""
    match = _TYPE_NAME.fullmatch(name)
    if match is None:
        raise ValueError(f"invalid ROS 2 message type name {name!r} (expected pkg/msg/Type)")
    package, kind, base = match.groups()
    return f"{package}/{kind or 'msg'}/{base}"


def type_name_of(message: object) -> str:
    """The "pkg/msg/Type" name of a generated ROS 2 message instance."""
    cls = type(message)
    parts = cls.__module__.split(".")
    if len(parts) < 2 or not hasattr(cls, "get_fields_and_field_types"):
        raise ValueError(f"{cls.__qualname__} is not a ROS 2 message class")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


@functools.lru_cache(maxsize=None)
def message_class(type_name: str) -> type:
    """The generated Python class of a message type; LookupError if it is not installed."""
    package, kind, base = normalize_type_name(type_name).split("/")
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), base)
    except (ImportError, AttributeError):
        raise LookupError(f"message type {package}/{kind}/{base} is not installed") from None


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The .msg text of a type and of every type nested in it, as rosbag2 writes MCAP schemas.

    Nested types follow depth-first, each once, in sorted order per message, each after a line
    of 80 '=' and a "MSG: pkg/Type" line."""
    package, kind, base = normalize_type_name(type_name).split("/")
    if kind != "msg":
        raise LookupError(f"no .msg definition for {type_name} (only msg types have one)")
    root = f"{package}/{base}"
    seen = {root}

    def expand(name: str) -> str:
        package, base = name.split("/")
        text = _share_file(package, f"msg/{base}.msg")
        parts = [text]
        for dependency in _dependencies(name, text):
            if dependency not in seen:
                seen.add(dependency)
                parts.append(f"{DEFINITION_SEPARATOR}\nMSG: {dependency}\n{expand(dependency)}")
        return "\n".join(parts)

    return expand(root)


def _share_file(package: str, relative: str) -> str:
    """The text of a file in a package's share directory; LookupError if it has none."""
    from ament_index_python.packages import get_package_share_directory

    try:
        share = Path(get_package_share_directory(package))
    except (LookupError, OSError):  # unknown package, or AMENT_PREFIX_PATH unset
        share = Path(sys.prefix) / "share" / package
    path = share / relative
    try:
        return path.read_text(encoding="utf-8")
    except OSError:
        raise LookupError(
            f"no definition of {package}/{Path(relative).with_suffix('')} (looked for {path})"
        ) from None


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type hash of a message type, from its package's type description (.json);
    "" where the package has none (as rosbag2 then writes)."""
    package, kind, base = normalize_type_name(type_name).split("/")
    try:
        hashes = json.loads(_share_file(package, f"{kind}/{base}.json"))["type_hashes"]
    except (LookupError, ValueError, KeyError, TypeError):
        return ""
    return next(
        (
            entry["hash_string"]
            for entry in hashes
            if entry.get("type_name") == f"{package}/{kind}/{base}"
        ),
        "",
    )


def stamp(t_ns: int):
    """builtin_interfaces/Time of a time in ns."""
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(int(t_ns), NS)
    return Time(sec=sec, nanosec=nanosec)


def _dependencies(name: str, text: str) -> list[str]:
    """The non-primitive field types of a .msg text as sorted "pkg/Type" names."""
    found = set()
    for line in text.splitlines():
        field_type = re.split(r"[\s\[<]", line.split("#", 1)[0].strip(), maxsplit=1)[0]
        if field_type and field_type not in _PRIMITIVES:
            if "/" not in field_type:
                field_type = (
                    "std_msgs/Header"
                    if field_type == "Header"
                    else f"{name.split('/')[0]}/{field_type}"
                )
            dep_package, _, dep_base = normalize_type_name(field_type).split("/")
            found.add(f"{dep_package}/{dep_base}")
    return sorted(found)
